# %% [markdown]
# # A study over packing seeds: intact against damaged frame
#
# One settled deposit is one sample of a granular column. The shipped `study_seeds` scene
# runs the intact (a/h = 0) and the damaged (a/h = 0.6) frame on packing samples of the
# small default deposit; both frames of a seed share one soil run. The members run on a
# local Dask cluster (one single-threaded worker per core).
#
# Run as a script, the study sits under `if __name__ == "__main__":` - the cluster's worker
# processes import the script again (Python's spawn), and must not start a study of their own.
# In a notebook `__name__` is `"__main__"` too, so the cells run as they are.

# %%
import sandframe

if __name__ == "__main__":
    study = sandframe.study("study_seeds", seeds=4, progress=True)
    table = study.to_dataframe()
    print(table[["structure.storey_crack_depth_ratios", "seed", "status", "top_peak_displacement_m"]])

# %% [markdown]
# Mean and 95 % confidence interval per grid point (Student's t over the seeds), and the
# damaged frame's difference from the intact one paired by seed: the same packing under both
# frames, far tighter than two packings.

# %%
if __name__ == "__main__":
    for point in study.stats["points"]:
        s = point["metrics"]["top_peak_displacement_m"]
        print(point["point"], f"{s['mean']:.4g} +- {s['half_width']:.2g} m (n={s['n']})")
    for pair in study.stats["paired"]:
        d = pair["metrics"]["top_peak_displacement_m"]
        low, high = d["ci_low"], d["ci_high"]
        print(pair["point"], "minus", pair["baseline"], f"{d['mean']:.3g} [{low:.3g}, {high:.3g}] m")
