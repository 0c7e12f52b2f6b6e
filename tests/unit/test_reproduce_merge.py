"""`sandframe reproduce --first-seed / --merge`: a seeded table grown by the seeds it lacks.

The joined table must be the table the whole seed set gives at once: every row's mean, CI and
sign verdict from all seeds' values, the presets' bulk state likewise."""

import json

import numpy as np
import pytest

from master.analysis.stats import mean_ci
from master.cli import main
from master.studies.reproduce import merge_seed_tables, seeds_table
from sandframe_common.errors import ConfigError, SandframeWarning

ROWS = (("ratio, dense", 1.0), ("change, dense [%]", 0.0))


def table(seeds: list[int], values: dict, with_list: bool = True) -> dict:
    """A seeded table over ``seeds``, each row's per-seed value from ``values[trend][seed]``."""
    rows = []
    for trend, ref in ROWS:
        v = [values[trend][s] for s in seeds]
        s = mean_ci(v)
        rows.append({"trend": trend, "paper": "> 1", "reference": ref, **s,
                     "resolved": bool(s["ci_low"] > ref or s["ci_high"] < ref), "values": v})  # fmt: skip
    phi = [values["phi"][s] for s in seeds]
    keys = ("packing_fraction", "void_ratio", "coordination_number")
    out = {
        "seeds": len(seeds),
        "quick": False,
        "duration_s": 3.0,
        "deposit": {"n_grains": 16000},
        "steady_from_s": 1.5,
        "rows": rows,
        "preset_density": {"dense": {k: {**mean_ci(phi), "values": phi} for k in keys}},
        "bedrock_only": {
            "frame_damaged_vs_intact_bedrock_pct": 30.0,
            "frame_acc_damaged_vs_intact_bedrock_pct": 20.0,
        },
        "frequencies_hz": {},
        "code_version": "c0de",
        "machine": {"cpu": "the test's", "numba": "0", "numpy": "0", "python": "3"},
    }
    if with_list:
        out["seed_list"] = list(seeds)
    return out


@pytest.fixture
def values():
    rng = np.random.default_rng(7)
    # the change row's sign is resolved over 8 seeds, not over 4: a merge must recompute verdicts
    return {"ratio, dense": {s: 1.5 + 0.1 * rng.standard_normal() for s in range(1, 9)},
            "change, dense [%]": {s: 1.0 + 1.5 * rng.standard_normal() for s in range(1, 9)},
            "phi": {s: 0.84 + 1e-3 * rng.standard_normal() for s in range(1, 9)}}  # fmt: skip


def test_merged_halves_equal_the_whole_seed_set(values):
    whole = table(list(range(1, 9)), values)
    # the first part as tables written before seed_list was recorded (seeds 1 .. n)
    merged = merge_seed_tables([table([1, 2, 3, 4], values, with_list=False), table([5, 6, 7, 8], values)])
    assert merged["seeds"] == 8 and merged["seed_list"] == list(range(1, 9))
    for got, want in zip(merged["rows"], whole["rows"], strict=True):
        assert got["values"] == want["values"]
        for k in ("n", "mean", "half_width", "resolved"):
            assert got[k] == pytest.approx(want[k], rel=1e-12), (got["trend"], k)
    phi = merged["preset_density"]["dense"]["packing_fraction"]
    assert phi["n"] == 8 and phi["mean"] == pytest.approx(np.mean(list(values["phi"].values())), rel=1e-12)


def test_merge_refuses_parts_of_other_runs_or_a_shared_seed(values):
    a, b = table([1, 2, 3, 4], values), table([5, 6, 7, 8], values)
    with pytest.raises(ConfigError, match=r"seeds \[4\] are in more than one table"):
        merge_seed_tables([a, table([4, 5, 6], values)])
    with pytest.raises(ConfigError, match=r"table 2 has deposit = .*8000.*table 1 .*16000"):
        merge_seed_tables([a, {**b, "deposit": {"n_grains": 8000}}])
    with pytest.raises(ConfigError, match="table 2 has duration_s = 2.0"):
        merge_seed_tables([a, {**b, "duration_s": 2.0}])
    with pytest.raises(ConfigError, match="1 table"):
        merge_seed_tables([a])
    with pytest.raises(ConfigError, match="ran other code .*c0de, 0ther"):
        merge_seed_tables([a, {**b, "code_version": "0ther"}])


def test_merge_warns_of_a_part_without_its_code_or_from_another_machine(values):
    a, b = table([1, 2, 3, 4], values), table([5, 6, 7, 8], values)
    old = {k: v for k, v in a.items() if k != "code_version"}  # a table written before they recorded it
    with pytest.warns(SandframeWarning, match="table 1 does not record the code it ran"):
        merged = merge_seed_tables([old, b])
    assert merged["code_version"] == "c0de"
    with pytest.warns(SandframeWarning, match="made on other machines"):
        merged = merge_seed_tables([a, {**b, "machine": {**b["machine"], "cpu": "another"}}])
    assert [m["cpu"] for m in merged["machine"]] == ["the test's", "another"]
    assert "Made on another (numba 0, numpy 0); the test's (numba 0, numpy 0)" in seeds_table(merged)
    older = [{k: v for k, v in t.items() if k not in ("machine", "code_version")} for t in (a, b)]
    with pytest.warns(SandframeWarning):
        assert "Made on" not in seeds_table(merge_seed_tables(older))  # nothing known, nothing said


def test_cli_merge_writes_the_joined_table(values, tmp_path, capsys):
    for name, seeds in (("a", [1, 2, 3]), ("b", [4, 5, 6, 7, 8])):
        (tmp_path / name).mkdir()
        (tmp_path / name / "reproduce-seeds.json").write_text(json.dumps(table(seeds, values)))
    out = tmp_path / "joined"
    args = ["reproduce", "--merge", str(tmp_path / "a"), str(tmp_path / "b" / "reproduce-seeds.json")]
    assert main([*args, "--out", str(out)]) == 0
    joined = json.loads((out / "reproduce-seeds.json").read_text())
    assert joined["seed_list"] == list(range(1, 9))
    assert "over 8 seeds" in (out / "reproduce-seeds.md").read_text()
    (tmp_path / "c").mkdir()
    (tmp_path / "c" / "reproduce-seeds.json").write_text("{not json")
    assert main(["reproduce", "--merge", str(tmp_path / "a"), str(tmp_path / "c"), "--out", str(out)]) == 2
    assert "cannot read a seeded table" in capsys.readouterr().err


@pytest.mark.parametrize(
    ("args", "says"),
    [
        (["--first-seed", "5", "--quick"], "--first-seed is for --seeds N"),
        (["--merge", "a", "b", "--seeds", "2"], "--merge joins tables already made and runs nothing"),
    ],
)
def test_cli_refuses_seed_flags_that_would_be_ignored(args, says, capsys):
    assert main(["reproduce", *args]) == 2
    assert says in capsys.readouterr().err
