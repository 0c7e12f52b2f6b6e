"""The monolithic reference: the scene's physics in-process, without FMI.

The cores are built from the same parameters through the same ``from_parameters`` as the
FMUs, and stepped by the same loop (master.cosim.Loop) on the same h and order: comparing
with ``run_cosim`` measures what the co-simulation layer costs and changes.
"""

import json
import time

from sandframe_common.errors import ConfigError

from .interrupt import Interrupt
from .loop import Loop, Result, split_signals
from .scene import Plan, is_soil_signal


def _frame_getters(model):
    """Recorded name -> getter of the frame model's outputs, as the FMU publishes them."""
    from frame_fmu.config import (
        BASE_REACTION,
        BASE_SHEAR,
        NODE_OUTPUTS,
        NODE_OUTPUTS_X,
        OUTPUT_NODES,
        node_dofs,
    )

    get = {BASE_REACTION[0]: lambda: getattr(model, BASE_REACTION[2]),
           BASE_SHEAR[0]: lambda: getattr(model, BASE_SHEAR[2])}  # fmt: skip
    for j, dof in enumerate(node_dofs(model.n_dof, OUTPUT_NODES), start=1):
        for q, _, attr in NODE_OUTPUTS + NODE_OUTPUTS_X:
            get[f"node{j}.{q}"] = lambda d=dof, a=attr: float(getattr(model, a)[d])
    return get


def run_monolithic(plan: Plan, progress: bool = False) -> Result:
    """The same physics in-process (the cores' models driven directly, no FMI)."""
    from frame_fmu.config import StructureConfig
    from frame_fmu.model import FrameModel
    from soil_fmu.config import SoilConfig
    from soil_fmu.model import SoilModel

    if plan.start_from is not None:
        raise ConfigError(
            "run.start_from forks a saved FMU state: run it co-simulated (without --monolithic)"
        )
    t_wall = time.perf_counter()
    try:
        soil = (
            SoilModel(SoilConfig.from_parameters(plan.soil_parameters())) if plan.soil is not None else None
        )
    except KeyboardInterrupt:
        return Result(plan, [], {}, complete=False, message=f"{Interrupt.why()} while settling",
                      interrupted=True)  # fmt: skip
    frames, signals = (
        [],
        [s for s in plan.signals if is_soil_signal(s) or s.startswith("bedrock_acceleration")],
    )
    sway_info = {}
    for label, params in plan.structures.items():
        model = FrameModel(StructureConfig.from_parameters(params))
        getters = _frame_getters(model)
        if plan.horizontal:
            from frame_fmu.config import OUTPUT_NODES, node_dofs

            sway_info.setdefault("sway_frequencies_hz", {})[label or "structure"] = (
                model.sway_modal.frequency_hz[:OUTPUT_NODES].tolist())  # fmt: skip
            sway_info.setdefault("node_heights_m", {})[label or "structure"] = [
                float(model.chain.height_m[d]) for d in node_dofs(model.n_dof, OUTPUT_NODES)]  # fmt: skip
        pairs = split_signals(label, plan.signals)
        signals += [k for k, _ in pairs]

        def step(t, h, a, a_x, model=model):
            model.advance(t, h, a, a_x)

        def get(pairs=pairs, getters=getters):
            return {k: getters[v]() for k, v in pairs}

        frames.append((step, get))
    if soil is not None:
        soil_names = [s for s in plan.signals if is_soil_signal(s)]

        def value(name):
            if name.startswith("probe"):  # probe{k}_{quantity}: the model's per-interface arrays
                k, q = name[5:].split("_", 1)
                return float(getattr(soil, f"probe_{q}")[int(k) - 1])
            return getattr(soil, name)

        def soil_get():
            base = {"surface_acceleration": soil.surface_acceleration}
            if plan.horizontal:
                base["surface_acceleration_x"] = soil.surface_acceleration_x
            return {**base, **{s: value(s) for s in soil_names}}

        def soil_step(t, h):
            soil.advance(t, h)

    loop = Loop(plan, tuple(signals), progress)
    complete, message, interrupted = loop.run(soil_step if soil else None, soil_get if soil else None, frames)
    info = {"grain_steps": soil.grain_steps, "deposit": json.loads(soil.deposit_state_json),
            "base_contact": soil.base_contact, "fixed_grains": soil.n_fixed} if soil else {}  # fmt: skip
    info.update(sway_info)
    if soil is not None and plan.n_probes:
        info.update(
            probe_heights_m=soil.probe_height_m.tolist(), surface_band_height_m=soil.surface_band_height_m
        )
    return loop.result(complete, message, interrupted, wall_s=time.perf_counter() - t_wall, info=info)
