"""The deposit as a geotechnical engineer reads it: what a run's ``deposit`` record says.

The soil FMU measures its settled state (soil_fmu.measure: packing fraction, void ratio,
coordination, rattlers, the stress profile against the overburden, K0, per layer) and hands it
over as its ``deposit_state`` variable; this module words and checks that record for the
master's start line, the summary and the plot.
"""


def unpack_deposit(packed: str) -> dict:
    """The soil FMU's ``deposit_state`` variable (JSON, zlib, base64) as a dict."""
    import base64
    import json
    import zlib

    return json.loads(zlib.decompress(base64.b64decode(packed)).decode())


def _fmt(x, spec: str) -> str:
    return "n/a" if x is None else format(x, spec)


def describe_deposit(state: dict) -> str:
    """One line: the sand a run stands on (a record of soil_fmu.measure's form)."""
    rattlers = state.get("rattler_fraction")
    target = state.get("density_target")
    asked = ""
    if target:
        asked = (
            f" [asked {target['asked']}: settling friction {target['settle_friction']:.4g}, found in "
            f"{len(target['settlings'])} settlings]"
        )
    return (
        f"bulk packing fraction {_fmt(state.get('packing_fraction'), '.3f')} "
        f"(void ratio {_fmt(state.get('void_ratio'), '.3f')}), coordination "
        f"{_fmt(state.get('coordination_number'), '.2f')} (mechanical "
        f"{_fmt(state.get('mechanical_coordination_number'), '.2f')}, "
        f"{_fmt(None if rattlers is None else 100 * rattlers, '.0f')} % rattlers), "
        f"K0 {_fmt(state.get('k0'), '.2f')}, stress / overburden "
        f"{_fmt(state.get('stress_over_overburden'), '.3f')}, settled height "
        f"{_fmt(state.get('settled_height_m'), '.3f')} m{asked}"
    )
