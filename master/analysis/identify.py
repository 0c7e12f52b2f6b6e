"""``sandframe identify``: the storeys' crack depth ratios back from natural frequencies.

The paper's future work: damage from what a sensor records. Two steps.

1. Natural frequencies, given or estimated from a run's recorded floor accelerations
   (:func:`estimate_frequencies`): with the base acceleration recorded too, the peaks of the
   floors' H1 transfer functions from the base (averaged over floors, normalised per floor);
   output-only, the peaks of the floors' averaged normalised spectra, the excitation's own
   frequency and harmonics left out. Peaks are refined by a parabola through the log spectrum.
2. Least squares on the frame model (:func:`identify`): the a/h of each storey (or one for
   all, ``uniform``) that reproduce the frequencies, residuals weighted by the frequency
   uncertainty (``noise_rel`` x f), bounded to [0, 0.95], from several starts. The
   uncertainty is the linearised covariance (J^T J)^-1 of the weighted residuals (a storey is
   "resolved" when its standard uncertainty is below 0.02); the identifiability statement
   comes from the singular values of J: a direction along which a change of 0.02 in a/h moves
   the frequencies by less than one standard uncertainty is not seen by the data, and the
   storeys that direction mixes cannot be told apart.

The frame model is the CrackedFrame FMU's own core (frame_fmu), evaluated in-process: an
inversion needs hundreds of eigen-solutions, not a co-simulation.
"""

import math

import numpy as np

from sandframe_common.errors import ConfigError

from .site import h1_estimate, sample_step

RESOLVE_STEP = 0.02  # the a/h change the data must resolve
PEAK_PROMINENCE = 2.0  # natural-log prominence of a spectral peak taken as a mode
MAX_RATIO = 0.95


def frame_frequencies(ratios, structure: dict | None = None) -> np.ndarray:
    """Natural frequencies [Hz] of the frame with these storey a/h (frame_fmu core)."""
    from frame_fmu.config import StructureConfig
    from frame_fmu.model import FrameModel

    params = {**(structure or {}), "structure_kind": "frame"}
    params["storey_crack_depth_ratios"] = " ".join(f"{float(r):.12g}" for r in np.atleast_1d(ratios))
    return np.asarray(FrameModel(StructureConfig.from_parameters(params)).modal.frequency_hz, dtype=float)


def n_storeys_of(structure: dict | None) -> int:
    """Storeys of the frame a [structure] table describes (the paper's four by default); a
    column is refused (its crack is one a/h at one element, not storeys')."""
    from frame_fmu.config import StructureConfig

    if (structure or {}).get("structure_kind", "frame") != "frame":
        raise ConfigError(
            f"identify: structure_kind = {structure['structure_kind']!r} is not allowed: identify inverts a "
            "frame's storey a/h (expected 'frame'); it used to invert the default frame instead"
        )
    return len(
        StructureConfig.from_parameters({**(structure or {}), "structure_kind": "frame"}).frame.storeys
    )


def identify(
    measured_hz,
    structure: dict | None = None,
    noise_rel: float = 0.01,
    uniform: bool = False,
    bootstrap: int = 0,
    seed: int = 0,
) -> dict:
    """Storey a/h from the lowest ``len(measured_hz)`` natural frequencies; see the module.

    ``bootstrap`` > 0: also that many re-identifications from the frequencies perturbed by
    their uncertainty (a parametric bootstrap); its spread replaces the linearised one where
    larger (the problem is nonlinear where the frequencies hardly see a storey)."""
    from scipy.optimize import least_squares

    f_meas = np.sort(np.asarray(measured_hz, dtype=float))
    if f_meas.size == 0 or not np.all(np.isfinite(f_meas)) or np.any(f_meas <= 0):
        raise ConfigError(f"frequencies = {measured_hz!r} are not allowed: expected positive numbers [Hz]")
    if not 0 < noise_rel < 1:
        raise ConfigError(f"noise_rel = {noise_rel!r} is not allowed: expected 0 < noise_rel < 1")
    n = n_storeys_of(structure)
    if f_meas.size > n:
        raise ConfigError(f"{f_meas.size} frequencies given; the frame has only {n} modes")
    m = f_meas.size
    sigma = noise_rel * f_meas

    def expand(x):
        return np.full(n, x[0]) if uniform else x

    def residual(x):
        return (frame_frequencies(expand(x), structure)[:m] - f_meas) / sigma

    k = 1 if uniform else n
    best = None
    for start in (0.05, 0.35, 0.65, 0.85):
        sol = least_squares(residual, np.full(k, start), bounds=(0.0, MAX_RATIO), diff_step=1e-5, x_scale=0.1)
        if best is None or sol.cost < best.cost:
            best = sol
    x, jac = best.x, best.jac
    boot = None
    if bootstrap > 0:
        rng = np.random.default_rng(seed)
        draws = []
        for _ in range(bootstrap):
            f_b = f_meas * (1.0 + noise_rel * rng.normal(size=m))
            r_b = least_squares(lambda y, fb=f_b: (frame_frequencies(expand(y), structure)[:m] - fb) / sigma,
                                x, bounds=(0.0, MAX_RATIO), diff_step=1e-5, x_scale=0.1)  # fmt: skip
            draws.append(r_b.x)
        boot = np.std(np.array(draws), axis=0, ddof=1)
    _, s, vt = np.linalg.svd(jac, full_matrices=True)
    s_full = np.zeros(k)
    s_full[: s.size] = s
    # var_j = sum_i v_ij^2 / s_i^2: a direction the data do not see (s_i = 0) leaves it unbounded
    with np.errstate(divide="ignore", invalid="ignore"):
        terms = np.where(np.abs(vt) > 1e-12, vt**2 / (s_full[:, None] ** 2), 0.0)
    std = np.sqrt(terms.sum(axis=0))
    if boot is not None:
        std = np.maximum(std, boot)
    weak = [vt[i] for i in range(k) if s_full[i] * RESOLVE_STEP < 1.0]
    groups = [sorted(int(j) + 1 for j in np.flatnonzero(np.abs(v) > 0.3)) for v in weak]
    groups = [g for g in groups if g]
    # a storey is resolved when its standard uncertainty is below the step asked for
    unresolved = [j for j in range(k) if not std[j] < RESOLVE_STEP]
    labels = ["all storeys"] if uniform else [f"storey {j + 1}" for j in range(n)]
    statement = []
    for j in range(k):
        res = "resolved" if j not in unresolved else "not resolved"
        spread = "unbounded" if not math.isfinite(std[j]) else f"{std[j]:.3f}"
        statement.append(f"{labels[j]}: a/h = {x[j]:.3f} +- {spread} ({res})")
    if groups and not uniform:
        mixes = [
            "storey " + str(g[0]) + " alone" if len(g) == 1 else "storeys " + " and ".join(map(str, g))
            for g in groups
        ]
        statement.append(
            f"{len(groups)} combination(s) of a/h change the frequencies by less than their uncertainty "
            f"for a step of {RESOLVE_STEP}: " + "; ".join(mixes) + " (the data cannot tell these apart)"
        )
    elif groups:
        statement.append(
            f"a change of {RESOLVE_STEP} in a/h moves the frequencies by less than their uncertainty"
        )
    if m < k:
        statement.append(
            f"{m} frequencies for {k} unknown a/h: at most {m} combinations of them are determined "
            "(use --uniform, or more modes)"
        )
    # Can the model reach the data at all? Residuals beyond 3 standard uncertainties mean no
    # a/h fits (a/h 0.95 with a cost of 1e9 came back 'resolved'): nothing is resolved then.
    f_model = frame_frequencies(expand(x), structure)[:m]
    resid = (f_model - f_meas) / sigma
    worst = int(np.argmax(np.abs(resid)))
    fits = bool(np.max(np.abs(resid)) <= 3.0)
    if not fits:
        unresolved = list(range(k))
        statement = [s.replace("(resolved)", "(not resolved)") for s in statement]
        statement.insert(
            0,
            f"no a/h reproduces these frequencies: mode {worst + 1} is {f_model[worst]:.4g} Hz in the "
            f"best fit against {f_meas[worst]:.4g} Hz measured, {abs(resid[worst]):.3g} standard "
            "uncertainties off (another frame, wrong modes, or a unit error?)",
        )
    at_bound = [j for j in range(k) if x[j] >= MAX_RATIO - 1e-6]
    if at_bound and fits:
        statement.append(f"{', '.join(labels[j] for j in at_bound)}: at the bound a/h = {MAX_RATIO}")
    std_out = np.full(n, std[0]) if uniform else std
    return {
        "fit": {"max_residual_sigma": float(np.max(np.abs(resid))), "consistent": fits},
        "crack_depth_ratios": expand(x).tolist(),
        "std": [None if not math.isfinite(v) else float(v) for v in std_out],
        "uniform": uniform,
        "frequencies_measured_hz": f_meas.tolist(),
        "frequencies_model_hz": f_model.tolist(),
        "noise_rel": noise_rel,
        "uncertainty": f"max(linearised, bootstrap of {bootstrap})" if bootstrap else "linearised (J^T J)^-1",
        "singular_values": s.tolist(),
        "unresolved_storeys": [j + 1 for j in unresolved] if not uniform else ([1] if unresolved else []),
        "identifiability": statement,
        "cost": float(best.cost),
    }


def reference_ratios(values, n: int) -> list[float]:
    """A known a/h to compare with: one value (every storey) or one per storey of the ``n``,
    bottom first, as a list or the frame parameter's space-separated text."""
    vals = [float(v) for v in (values.split() if isinstance(values, str) else np.atleast_1d(values))]
    if len(vals) == 1:
        vals = vals * n
    if len(vals) != n or not all(0.0 <= v < 1.0 for v in vals):
        raise ConfigError(f"true a/h = {values!r} is not allowed: expected 1 or {n} values in [0, 1)")
    return vals


# --------------------------------------------------------------------------- frequencies from a run


def _refine(f, p, k):
    if 0 < k < f.size - 1 and p[k - 1] > 0 and p[k] > 0 and p[k + 1] > 0:
        a, b, c = np.log(p[k - 1]), np.log(p[k]), np.log(p[k + 1])
        den = a - 2 * b + c
        if den < 0:
            return float(f[k] + 0.5 * (a - c) / den * (f[1] - f[0]))
    return float(f[k])


def input_band(pxx: np.ndarray, dynamic_range: float = 1e-6) -> np.ndarray:
    """The bins up to the highest where the input's power is within ``dynamic_range`` of its
    peak: above it (above a record's band) H1 divides one tiny power by another and its humps
    are not modes. Below it every bin counts: a harmonic input's power between its lines is 1e-8
    of the line and more, and the modes sit there (a threshold on each bin left them out), and
    a mode below a harmonic input's frequency is reached through the run's own low-frequency
    content, which a lower cut would hang on."""
    live = np.flatnonzero(pxx >= dynamic_range * pxx.max())
    band = np.zeros(pxx.shape, dtype=bool)
    band[: (live[-1] + 1) if live.size else pxx.size] = True
    return band


def estimate_frequencies(t_s, floors: list, n_modes: int, base=None, excitation_hz: float | None = None,
                         nperseg: int | None = None,
                         prominence: float = PEAK_PROMINENCE) -> dict:  # fmt: skip
    """The ``n_modes`` lowest spectral peaks (log prominence > ``prominence``, default 2) of the
    floors' accelerations.

    With ``base`` (its acceleration): the floors' |H1| from the base, each normalised by its
    maximum, averaged. Without: the floors' Welch spectra, each normalised by its total,
    averaged; then the excitation frequency and its harmonics (+- 2 bins) are left out."""
    from scipy import signal

    h = sample_step(t_s)
    n = len(t_s)
    nperseg = nperseg or max(64, 2 ** int(math.floor(math.log2(max(n // 4, 64)))))
    nperseg = min(nperseg, n)
    fs = 1.0 / h
    spectra = []
    powered = None
    for acc in floors:
        acc = np.asarray(acc, dtype=float)
        if base is not None:
            f, h1, pxx, _ = h1_estimate(np.asarray(base, dtype=float), acc, fs, nperseg)
            powered = input_band(pxx)
            v = np.abs(h1)
            spectra.append(v / max(v[1:][powered[1:]].max(), 1e-300))
        else:
            f, p = signal.welch(acc, fs=fs, nperseg=nperseg)
            spectra.append(p / max(p.sum(), 1e-300))
    avg = np.mean(spectra, axis=0)
    mask = f > 0
    if powered is not None:
        mask &= powered
    if base is None and excitation_hz:
        df = f[1] - f[0]
        k = np.rint(f / excitation_hz)  # the nearest harmonic of each bin: one pass, any frequency
        mask &= ~((k >= 1) & (np.abs(f - k * excitation_hz) <= 2 * df))
    work = np.where(mask, avg, 0.0)
    # e^2 above its surroundings: with segments of a quarter record, Welch's scatter makes
    # noise peaks of up to e^1.4 (seen on white noise), a lightly damped mode e^5 and more
    peaks, _ = signal.find_peaks(np.log(np.maximum(work, 1e-300)), prominence=prominence)
    peaks = [p for p in peaks if mask[p]]
    if len(peaks) < n_modes:
        raise ConfigError(
            f"found {len(peaks)} spectral peak(s), fewer than the {n_modes} modes asked for: a longer record "
            "or fewer modes"
        )
    chosen = sorted(peaks)[:n_modes]  # the lowest modes: what identify() matches them to
    return {
        "frequencies_hz": [_refine(f, avg, int(k)) for k in chosen],
        "method": "H1 floor/base peaks" if base is not None else "output-only peak picking",
        "resolution_hz": float(f[1] - f[0]),
        "nperseg": nperseg,
    }


def frequencies_from_run(
    t_s,
    signals: dict,
    n_modes: int,
    output_only: bool = False,
    excitation_hz: float | None = None,
    nperseg=None,
    where: str = "the run",
) -> dict:
    """Frequencies estimated from a run's recorded floor accelerations (``signals`` by name):
    floor/base H1 peaks with the surface (or bedrock) record as the base, or output-only."""
    floors = [v for name, v in signals.items() if name.startswith("node") and name.endswith(".acceleration")]
    if not floors:
        raise ConfigError(f"identify: {where} recorded no floor accelerations (nodeN.acceleration)")
    base = None
    for key in ("surface_acceleration", "bedrock_acceleration"):
        if key in signals and not output_only:
            base = signals[key]
            break
    return estimate_frequencies(t_s, floors, n_modes, base=base, excitation_hz=excitation_hz, nperseg=nperseg)


# --------------------------------------------------------------------------- sway


def _sway_frame(structure: dict | None):
    """(intact storey sway stiffnesses [N/m], floor masses [kg], storeys) of a [structure] frame."""
    from frame_fmu.config import StructureConfig
    from frame_fmu.structure import storey_sway_stiffness

    n_storeys_of(structure)  # a column is refused, naming the key
    params = {**(structure or {}), "structure_kind": "frame", "storey_crack_depth_ratios": "0"}
    storeys = StructureConfig.from_parameters(params).frame.storeys
    k0 = np.array([storey_sway_stiffness(s) for s in storeys])
    return k0, np.array([s.floor_mass_kg for s in storeys]), storeys


def sway_frequencies(stiffness_ratios, k0, mass) -> np.ndarray:
    """Sway frequencies [Hz] of the shear frame whose storey i has stiffness ratios[i] * k0[i]."""
    import scipy.linalg

    from frame_fmu.sway import chain_matrices

    sw = chain_matrices(np.asarray(stiffness_ratios, dtype=float) * k0, mass, np.arange(mass.size) + 1.0)
    lam = scipy.linalg.eigh(sw.stiffness, np.diag(sw.mass), eigvals_only=True)
    return np.sqrt(np.clip(lam, 0.0, None)) / (2.0 * math.pi)


def depth_for_ratio(storey, xi: float, ratio: float, crack_form: str = "ostachowicz") -> float | None:
    """The crack depth a/d at position xi that gives a storey column the stiffness ratio k/k0
    (the closed form, frame_fmu.sway.fixed_fixed_ratio); None where no a/d <= 0.6 does."""
    from scipy.optimize import brentq

    from frame_fmu.sway import MAX_BENDING_DEPTH_RATIO, fixed_fixed_ratio, rotational_crack_compliance

    sec = storey.section
    ei = sec.youngs_modulus_pa * sec.second_moment_m4

    def k_ratio(depth):
        c = rotational_crack_compliance(sec.youngs_modulus_pa, sec.second_moment_m4, sec.depth_m,
                                        sec.poisson, depth, crack_form)  # fmt: skip
        return fixed_fixed_ratio(ei * c / storey.height_m, xi)

    if ratio >= 1.0:
        return 0.0
    deepest = k_ratio(MAX_BENDING_DEPTH_RATIO)
    if ratio < deepest or deepest > 1.0 - 1e-9:
        return None
    return float(brentq(lambda d: k_ratio(d) - ratio, 0.0, MAX_BENDING_DEPTH_RATIO, xtol=1e-10))


MIN_STIFFNESS_RATIO = 0.05
# Shaken at its base, a shear frame's higher sway modes take little of the motion: the paper
# frame's effective modal masses (storey 1 cracked a/d 0.5) are 96 %, 3.7 %, 0.36 % and 0.04 %.
# Mode 3's floor/base H1 peak stands about e^1 above its troughs, not e^2 (white noise, 2 %
# damping, 40 s); mode 4 is not seen at all.
SWAY_PEAK_PROMINENCE = 1.0
ALTERNATIVE_POSITIONS = (0.0, 0.1, 0.2, 0.3, 0.4)


def identify_sway(
    measured_hz,
    structure: dict | None = None,
    noise_rel: float = 0.01,
    bootstrap: int = 200,
    seed: int = 0,
    crack_position: float | None = None,
) -> dict:
    """Storey sway stiffnesses, then crack depths at a given position, from sway frequencies.

    1. The storeys' stiffness ratios k/k0 (k0: 12 E I / L^3 a column) that reproduce the lowest
       ``len(measured_hz)`` sway frequencies, bounded least squares on the shear frame, with a
       parametric bootstrap (``bootstrap`` draws of the frequencies perturbed by ``noise_rel``):
       what the frequencies determine.
    2. Each ratio turned into a crack depth a/d at ``crack_position`` (xi along the column; the
       scene's storey_crack_positions, else 0 = the base) through the fixed-fixed closed form,
       the bootstrap draws with it (a 95 % percentile interval).

    One frequency per storey fixes one stiffness per storey, not a depth and a position: the same
    k/k0 comes from a shallower crack at an end or a deeper one nearer mid-height (xi and 1 - xi
    alike; at mid-height none), so the result lists the depth each position would need."""
    from scipy.optimize import least_squares

    f_meas = np.sort(np.asarray(measured_hz, dtype=float))
    if f_meas.size == 0 or not np.all(np.isfinite(f_meas)) or np.any(f_meas <= 0):
        raise ConfigError(f"frequencies = {measured_hz!r} are not allowed: expected positive numbers [Hz]")
    if not 0 < noise_rel < 1:
        raise ConfigError(f"noise_rel = {noise_rel!r} is not allowed: expected 0 < noise_rel < 1")
    if bootstrap == 1 or bootstrap < 0:
        raise ConfigError(f"bootstrap = {bootstrap!r} is not allowed: expected 0 or at least 2 draws")
    k0, mass, storeys = _sway_frame(structure)
    n = k0.size
    if f_meas.size > n:
        raise ConfigError(f"{f_meas.size} sway frequencies given; the frame has only {n} sway modes")
    if crack_position is None:
        crack_position = storeys[0].crack_position
    if not 0.0 <= float(crack_position) <= 1.0:
        raise ConfigError(f"crack_position = {crack_position!r} is not allowed: expected 0 <= xi <= 1")
    xi = float(crack_position)
    m, sigma = f_meas.size, noise_rel * f_meas

    def fit(target, x0):
        return least_squares(lambda r: (sway_frequencies(r, k0, mass)[:m] - target) / sigma, x0,
                             bounds=(MIN_STIFFNESS_RATIO, 1.0), diff_step=1e-6, x_scale=0.1)  # fmt: skip

    best = min((fit(f_meas, np.full(n, s)) for s in (0.3, 0.6, 0.95)), key=lambda sol: sol.cost)
    ratios = best.x
    _, s, _ = np.linalg.svd(best.jac)
    draws = None
    if bootstrap:
        rng = np.random.default_rng(seed)
        draws = np.array([fit(f_meas * (1.0 + noise_rel * rng.normal(size=m)), ratios).x
                          for _ in range(bootstrap)])  # fmt: skip
    f_model = sway_frequencies(ratios, k0, mass)[:m]
    resid = (f_model - f_meas) / sigma
    storeys_out, statement = [], []
    form = (structure or {}).get("crack_compliance_form", "ostachowicz")
    for i, st in enumerate(storeys):
        row = {
            "storey": i + 1,
            "stiffness_ratio": float(ratios[i]),
            "stiffness_n_m": float(ratios[i] * k0[i]),
        }
        depth = depth_for_ratio(st, xi, ratios[i], form)
        row["crack_depth_ratio"] = depth
        if draws is not None:
            lo, hi = np.percentile(draws[:, i], [2.5, 97.5])
            row["stiffness_ratio_ci"] = [float(lo), float(hi)]
            # a draw no crack of a/d <= 0.6 explains counts as deeper than 0.6 (inf): an interval
            # that reaches it says so (None for its end) instead of dropping those draws
            d = [depth_for_ratio(st, xi, r, form) for r in draws[:, i]]
            d = np.array([math.inf if v is None else v for v in d])
            lo, hi = (float(v) for v in np.percentile(d, [2.5, 97.5]))
            row["crack_depth_ci"] = [None if math.isinf(lo) else lo, None if math.isinf(hi) else hi]
            row["draws_beyond_0.6"] = int(np.isinf(d).sum())
        row["depth_at_other_positions"] = {f"{p:g}": depth_for_ratio(st, p, ratios[i], form)
                                           for p in ALTERNATIVE_POSITIONS}  # fmt: skip
        storeys_out.append(row)
        d_txt = "no crack of a/d <= 0.6 there" if depth is None else f"a/d = {depth:.3f}"
        ci = row.get("crack_depth_ci")
        ci_txt = ""
        if ci:
            ends = ["> 0.6" if v is None else f"{v:.3f}" for v in ci]
            ci_txt = f" (95 % bootstrap interval [{ends[0]}, {ends[1]}])"
        statement.append(f"storey {i + 1}: k/k0 = {ratios[i]:.3f}; at xi = {xi:g}: {d_txt}{ci_txt}")
    softest = int(np.argmin(ratios))
    alternatives = storeys_out[softest]["depth_at_other_positions"]
    need = [f"a/d {'> 0.6' if v is None else f'{v:.2f}'} at xi = {p}" for p, v in alternatives.items()]
    statement.append(
        "depth and position are not told apart by one frequency per storey: storey "
        f"{softest + 1}'s k/k0 = {ratios[softest]:.3f} needs "
        + "; ".join(need)
        + " (xi and 1 - xi alike; at mid-height no crack softens a storey)"
    )  # fmt: skip
    if m < n:
        statement.append(
            f"{m} frequencies for {n} storey stiffnesses: at most {m} combinations are determined"
        )
    fits = bool(np.max(np.abs(resid)) <= 3.0)
    if not fits:
        off = float(np.max(np.abs(resid)))
        statement.insert(0, f"no storey stiffnesses reproduce these frequencies ({off:.3g} standard "
                            "uncertainties off): another frame, wrong modes or a unit error?")  # fmt: skip
    return {
        "direction": "horizontal",
        "fit": {"max_residual_sigma": float(np.max(np.abs(resid))), "consistent": fits},
        "crack_position": xi,
        "storeys": storeys_out,
        "frequencies_measured_hz": f_meas.tolist(),
        "frequencies_model_hz": f_model.tolist(),
        "noise_rel": noise_rel,
        "bootstrap": bootstrap,
        "singular_values": s.tolist(),
        "identifiability": statement,
    }


def sway_frequencies_from_run(t_s, signals: dict, n_modes: int, output_only=False, excitation_hz=None,
                              nperseg=None, where: str = "the run") -> dict:  # fmt: skip
    """Sway frequencies from a run's floors' horizontal accelerations, H1 from the surface's (or
    bedrock's) horizontal record, or output-only."""
    floors = [
        v for name, v in signals.items() if name.startswith("node") and name.endswith(".acceleration_x")
    ]
    if not floors:
        raise ConfigError(
            f"identify: {where} recorded no horizontal floor accelerations (nodeN.acceleration_x)"
        )
    base = None
    for key in ("surface_acceleration_x", "bedrock_acceleration_x"):
        if key in signals and not output_only:
            base = signals[key]
            break
    return estimate_frequencies(t_s, floors, n_modes, base=base, excitation_hz=excitation_hz, nperseg=nperseg,
                                prominence=SWAY_PEAK_PROMINENCE)  # fmt: skip
