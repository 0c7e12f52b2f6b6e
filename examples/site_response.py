# %% [markdown]
# # Site response of a small deposit under white noise
#
# The shipped `site_response` scene: a 400-grain, four-layer deposit (no structure), 2 s of
# band-limited white noise (5-200 Hz, 0.5 m/s2 RMS) at the base, then the base at rest, with
# probes at the layer interfaces. The run measures the transfer function, the resonances in
# order, the response spectra and the depth profile.

# %%
import matplotlib.pyplot as plt

import sandframe

result = sandframe.run("site_response", progress=True)
site = result.summary["site_response"]
for mode in site["resonances"]["resonances"]:
    f_hz, amp, coh = mode["frequency_hz"], mode["amplitude"], mode["coherence"]
    print(f"resonance {f_hz:.1f} Hz, |H1| {amp:.1f}, coherence {coh:.2f}")
decay = site["resonances"].get("free_decay")
if decay:  # f1's damping from the ring-down after the noise stops
    print(f"f1's damping from the ring-down: {decay['damping_ratio']:.4f} over {decay['cycles']:.0f} cycles")

# %% [markdown]
# Peak acceleration against depth: the bedrock, each layer interface and the surface band.

# %%
points = site["depth_profile"]["points"]
depth = [p["depth_m"] for p in points]
peak = [p["peak_acceleration_m_s2"] for p in points]
fig, ax = plt.subplots(figsize=(4, 5))
ax.plot(peak, depth, "o-")
ax.invert_yaxis()
ax.set_xlabel("peak acceleration [m/s2]")
ax.set_ylabel("depth below the surface [m]")
fig.savefig("site_response_profile.png", dpi=100)
