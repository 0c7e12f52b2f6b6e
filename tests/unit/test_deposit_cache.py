"""The deposit cache: a damaged or physically wrong entry is named, removed and settled again."""

import numpy as np
import pytest

from sandframe_common.errors import SandframeWarning
from soil_fmu.config import Deposit, default_layers
from soil_fmu.packing import cache_dir, check_settled_state, deposit_key, load_or_settle


@pytest.fixture(scope="module")
def settled(tmp_path_factory):
    """The deposit settled once, and its cache entry's bytes."""
    mp = pytest.MonkeyPatch()
    mp.setenv("SANDFRAME_CACHE", str(tmp_path_factory.mktemp("cache")))
    dep = Deposit(width_m=0.25, layers=default_layers(n_layers=2, n_grains=120, height_m=0.2, width_m=0.25))
    good, cached = load_or_settle(dep)
    assert not cached
    blob = (cache_dir() / f"deposit-{deposit_key(dep)}.npz").read_bytes()
    mp.undo()
    return dep, good, blob


@pytest.fixture()
def deposit(settled, tmp_path, monkeypatch):
    """A cache of its own holding the settled entry: (deposit, its state, the entry's path)."""
    dep, good, blob = settled
    monkeypatch.setenv("SANDFRAME_CACHE", str(tmp_path))
    path = cache_dir() / f"deposit-{deposit_key(dep)}.npz"
    path.write_bytes(blob)
    return dep, good, path


def settled_again(dep, good, path, message):
    with pytest.warns(SandframeWarning, match=rf"deposit cache entry {path}.* cannot be used .*{message}"):
        state, cached = load_or_settle(dep)
    assert not cached  # settled again...
    np.testing.assert_array_equal(state["pos"], good["pos"])  # ... to the same deposit (same seed)
    again, cached = load_or_settle(dep)  # and the entry written anew is used
    assert cached
    np.testing.assert_array_equal(again["pos"], good["pos"])


@pytest.mark.parametrize("damage", ["truncate", "empty", "garbage"])
def test_an_unreadable_entry_is_replaced(damage, deposit):
    dep, good, path = deposit
    blob = path.read_bytes()
    path.write_bytes({"truncate": blob[: len(blob) // 2], "empty": b"", "garbage": b"not a zip"}[damage])
    settled_again(dep, good, path, "")


# Valid archives holding a deposit that is not this one's settling: each was used before (the
# positions scaled by 1e6 ran 'complete' with a 289 713 m deposit and a free-falling surface;
# a zero radius or a negative mass failed every later run with a division by zero).
WRONG = {
    "positions x 1e6": (lambda s: s.update(pos=s["pos"] * 1e6), "outside the periodic column"),
    "a zero radius": (lambda s: s["radius"].__setitem__(0, 0.0), "radii lie outside"),
    "negative masses": (lambda s: s.update(mass=-s["mass"]), "masses are not those"),
    "two grains in one place": (lambda s: s["pos"].__setitem__(1, s["pos"][s["nb_j"][0]]), "overlap"),
    "another grain count": (lambda s: s.update(pos=s["pos"][:-1]), "grains, not 120"),
    "a NaN height": (lambda s: s["pos"].__setitem__((3, 1), np.nan), "non-finite"),
    # every grain lifted 5 cm: inside every range, but resting on nothing (it failed each later
    # run at start with numpy's "zero-size array to reduction operation maximum", and was kept)
    "every grain lifted 5 cm": (
        lambda s: s["pos"].__setitem__((slice(None), 1), s["pos"][:, 1] + 0.05),
        "no grain rests on the base",
    ),
}


@pytest.mark.parametrize("case", list(WRONG))
def test_a_physically_wrong_entry_is_refused(case, deposit):
    dep, good, _ = deposit
    state = {k: np.array(v, copy=True) for k, v in good.items()}
    alter, message = WRONG[case]
    if case == "two grains in one place":  # grain 0's first listed neighbour on top of it
        state["pos"][state["nb_j"][0]] = state["pos"][0]
    else:
        alter(state)
    with pytest.raises(ValueError, match=message):
        check_settled_state(state, dep)


def test_a_physically_wrong_cache_entry_is_settled_again(deposit):
    dep, good, path = deposit
    with np.load(path) as z:
        state = {k: z[k].copy() for k in z.files}
    np.savez(path, **{**state, "pos": state["pos"] * 1e6})
    settled_again(dep, good, path, "outside the periodic column")


def test_a_real_settling_passes_the_check(deposit):
    dep, good, _ = deposit
    check_settled_state(good, dep)  # no error: the check refuses only what is wrong


def test_an_entry_the_model_cannot_start_from_is_named_removed_and_settled_again(deposit, monkeypatch):
    # Whatever passes the check but fails when the model starts from it is the cache's fault
    # too: named, removed, settled again, the run goes on (the entry used to stay and fail
    # every later run the same way).
    from soil_fmu import model as soil_model
    from soil_fmu.config import SoilConfig

    dep, good, path = deposit
    real = soil_model.SoilModel._start
    calls = []

    def start_once_broken(self, config, state):
        calls.append(self.from_cache)
        if self.from_cache and len(calls) == 1:
            raise ValueError("zero-size array to reduction operation maximum which has no identity")
        return real(self, config, state)

    monkeypatch.setattr(soil_model.SoilModel, "_start", start_once_broken)
    config = SoilConfig(deposit=dep)
    with pytest.warns(
        SandframeWarning, match=rf"deposit cache entry {path} cannot be used \(the model cannot start"
    ):
        model = soil_model.SoilModel(config)
    assert calls == [True, False] and not model.from_cache
    np.testing.assert_array_equal(model.system.pos, good["pos"])  # the same deposit, settled again
    assert path.exists()  # written anew by the settling


def test_an_empty_sandframe_cache_is_unset(monkeypatch):
    """`SANDFRAME_CACHE=` (set, empty) is the default cache, not the current folder."""
    from pathlib import Path

    from sandframe_common.bootstrap import cache_root

    monkeypatch.setenv("SANDFRAME_CACHE", "")
    assert cache_root() == Path.home() / ".cache" / "sandframe"
    monkeypatch.setenv("SANDFRAME_CACHE", "/somewhere/else")
    assert cache_root() == Path("/somewhere/else")
