"""The deposit cache: a damaged entry is named, removed and settled again."""

import numpy as np
import pytest


@pytest.mark.parametrize("damage", ["truncate", "empty", "garbage"])
def test_damaged_cache_entry_is_replaced(damage, tmp_path, monkeypatch):
    from soil_fmu.config import Deposit, default_layers
    from soil_fmu.packing import cache_dir, deposit_key, load_or_settle

    monkeypatch.setenv("SANDFRAME_CACHE", str(tmp_path))
    dep = Deposit(width_m=0.25, layers=default_layers(n_layers=2, n_grains=120, height_m=0.2, width_m=0.25))
    good, cached = load_or_settle(dep)
    assert not cached
    path = cache_dir() / f"deposit-{deposit_key(dep)}.npz"
    blob = path.read_bytes()
    path.write_bytes({"truncate": blob[: len(blob) // 2], "empty": b"", "garbage": b"not a zip"}[damage])
    with pytest.warns(UserWarning, match=rf"deposit cache entry {path}.* cannot be used"):
        state, cached = load_or_settle(dep)
    assert not cached  # settled again...
    np.testing.assert_array_equal(state["pos"], good["pos"])  # ... to the same deposit (same seed)
    again, cached = load_or_settle(dep)  # and the entry written anew is used
    assert cached
    np.testing.assert_array_equal(again["pos"], good["pos"])
