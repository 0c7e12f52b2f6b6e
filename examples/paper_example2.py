# %% [markdown]
# # The paper's example 2: a cracked frame on the dense deposit
#
# The four-storey frame with cracks of depth ratio a/h = 0.6 in every storey, on the paper's
# 4000-grain, 1.9 m four-layer dense deposit, 3 s of bedrock displacement 0.4 mm at 20 Hz.
# The first run settles the deposit (about a minute on 2 cores) and caches it.

# %%
import matplotlib.pyplot as plt

import sandframe

result = sandframe.run("example2_frame_surface", progress=True)
print(result)
print("frame's natural frequencies [Hz]:", result.summary["frequencies_hz"])
print("deposit packing fraction:", round(result.summary["deposit"]["packing_fraction"], 4))

# %% [markdown]
# Bedrock (accelerogram 1) against the free surface (accelerogram 2), and the top floor.

# %%
df = result.to_dataframe()
fig, (ax1, ax2) = plt.subplots(2, 1, sharex=True, figsize=(9, 5))
df[["surface_acceleration [m/s2]", "bedrock_acceleration [m/s2]"]].plot(ax=ax1, lw=0.8)
df["node4.displacement [m]"].plot(ax=ax2, lw=0.8)
ax1.set_ylabel("acceleration [m/s2]")
ax2.set_ylabel("top floor [m]")
fig.savefig("paper_example2.png", dpi=100)

# %% [markdown]
# The surface's peak over the bedrock's: the grains near the surface lift off and land in
# impacts, so this peak ratio is large and noisy; the Fourier ratio at 20 Hz is the steadier
# measure of amplification (see the validation pages).

# %%
print("peak amplification:", round(result.summary["amplification_peak_surface_over_bedrock"], 2))
