"""pythonfmu adapter: the CrackedFrame co-simulation FMU over :class:`frame_fmu.model.FrameModel`.

A table, not logic: the parameters come from ``frame_fmu.config.PARAMETERS`` and become a
:class:`~frame_fmu.config.StructureConfig` through ``StructureConfig.from_parameters``; the
guarded base (sandframe_common.fmi_slave) handles statuses. ``__init__`` runs at build time,
at every instantiate and at reset: it only registers variables. The model is built in
``exit_initialization_mode``. The build copies this file under a unique module name (several
FMUs share one interpreter under fmpy), so imports here are absolute.

Output nodes: the FMU has ``frame_fmu.config.OUTPUT_NODES`` output nodes unless its build
chose another count (resources/frame_layout.json); their quantities come from
``NODE_OUTPUTS`` and their DOFs from ``node_dofs`` (the last node is always the top);
``nodeJ.height_m`` (local) says where each is.
"""

import json
import os

try:  # inside an FMU: run the packages it carries, from a stable per-user copy (warm numba cache)
    import sandframe_bootstrap
except ImportError:  # in-process or at build time: the installed packages
    sandframe_bootstrap = None
if sandframe_bootstrap is not None:
    sandframe_bootstrap.use_bundle(os.path.dirname(os.path.abspath(__file__)))
    sandframe_bootstrap.require(os.path.dirname(os.path.abspath(__file__)))  # numpy & co., or what to do

from pythonfmu import DefaultExperiment, Fmi2Causality, Fmi2Variability, Real
from pythonfmu.enums import Fmi2Initial

from frame_fmu.config import (
    BASE_REACTION,
    BASE_SHEAR,
    NODE_OUTPUTS,
    NODE_OUTPUTS_X,
    OUTPUT_NODES,
    PARAMETERS,
    node_dofs,
)
from sandframe_common.fmi_slave import GuardedSlave

LAYOUT_FILE = "frame_layout.json"


def _read_layout(resources) -> int:
    """Output-node count from the FMU's resources (the default without a resources folder)."""
    if not resources:
        return OUTPUT_NODES
    try:
        with open(os.path.join(resources, LAYOUT_FILE)) as fh:
            return int(json.load(fh)["output_nodes"])
    except (OSError, ValueError, KeyError, TypeError):
        return OUTPUT_NODES


class CrackedFrame(GuardedSlave):
    """The CrackedFrame co-simulation FMU: a table of variables over :class:`FrameModel`."""

    author = "sandframe"
    # 1 s at a 1 ms communication step: fmpy's simulate steps a co-simulation FMU at its output
    # interval, which it doubles while the run has more than 1000 of them (3 s gave 4 ms), so
    # a plain `fmpy simulate` gets 1 ms. For the paper's 3 s: --stop-time 3 --output-interval 1e-3.
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=1.0, step_size=1e-3)
    description = (
        "Cracked column or multi-storey lumped-mass frame, axial and in sway (shear frame / "
        "Euler-Bernoulli cantilever, cracks as rotational springs), fracture-mechanics crack "
        "springs, Rayleigh damping, Newmark average acceleration; inputs: vertical and horizontal "
        "base acceleration"
    )

    parameters = PARAMETERS

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.n_out = _read_layout(self.resources)
        self.base_acceleration = 0.0
        self.base_reaction_force = 0.0
        # node values by quantity (NODE_OUTPUTS), heights and frequencies: one slot per node
        self._node = {q: [0.0] * self.n_out for q, _, _ in NODE_OUTPUTS + NODE_OUTPUTS_X}
        self._height = [0.0] * self.n_out
        self._freq = [0.0] * self.n_out
        self._freq_x = [0.0] * self.n_out
        self.base_acceleration_x = 0.0
        self.base_shear_force = 0.0
        self._node_dof = list(range(self.n_out))
        self.register_variable(
            Real(
                "base_acceleration",
                causality=Fmi2Causality.input,
                description="absolute vertical acceleration of the base [m/s2]",
            )
        )
        out = dict(
            causality=Fmi2Causality.output, variability=Fmi2Variability.continuous, initial=Fmi2Initial.exact
        )
        local = dict(
            causality=Fmi2Causality.local, variability=Fmi2Variability.fixed, initial=Fmi2Initial.calculated
        )

        def node_outputs(table):  # every output node's quantities of one table, node by node
            for j in range(self.n_out):
                for q, desc, _ in table:
                    getter = lambda j=j, v=self._node[q]: v[j]  # noqa: E731
                    self.register_variable(
                        Real(f"node{j + 1}.{q}", description=f"output node {j + 1}: {desc}", getter=getter,
                             **out),
                        nested=False,
                    )  # fmt: skip

        node_outputs(NODE_OUTPUTS)
        self.register_variable(Real(BASE_REACTION[0], description=BASE_REACTION[1], **out))
        for j in range(self.n_out):
            height = (
                f"node{j + 1}.height_m",
                f"output node {j + 1}: height above the base [m]",
                self._height,
            )
            freq = (
                f"frequency_mode{j + 1}_hz",
                f"natural frequency of mode {j + 1} (0 if the structure has fewer modes) [Hz]",
                self._freq,
            )
            for name, desc, values in (height, freq):
                self.register_variable(
                    Real(name, description=desc, getter=lambda j=j, v=values: v[j], **local), nested=False
                )
        # Sway, after every axial variable (their value references stay as they were).
        self.register_variable(
            Real(
                "base_acceleration_x",
                causality=Fmi2Causality.input,
                description="absolute horizontal acceleration of the base (drives the sway) [m/s2]",
            )
        )
        node_outputs(NODE_OUTPUTS_X)
        self.register_variable(Real(BASE_SHEAR[0], description=BASE_SHEAR[1], **out))
        for j in range(self.n_out):
            self.register_variable(
                Real(
                    f"frequency_sway_mode{j + 1}_hz",
                    description=f"natural frequency of sway mode {j + 1} (0 if none, or if the structure "
                    "cannot sway) [Hz]",
                    getter=lambda j=j: self._freq_x[j],
                    **local,
                ),
                nested=False,
            )

    # -- lifecycle -------------------------------------------------------------------------
    def build_model(self, values: dict):
        """The frame model of the FMU's parameters, and its output nodes' DOFs, heights and frequencies."""
        from frame_fmu.config import StructureConfig
        from frame_fmu.model import FrameModel

        model = FrameModel(StructureConfig.from_parameters(values))
        self._node_dof = node_dofs(model.n_dof, self.n_out)
        freq = model.modal.frequency_hz
        freq_x = model.sway_modal.frequency_hz
        for j in range(self.n_out):
            self._height[j] = float(model.chain.height_m[self._node_dof[j]])
            self._freq[j] = float(freq[j]) if j < freq.size else 0.0
            self._freq_x[j] = float(freq_x[j]) if j < freq_x.size else 0.0
        return model

    def publish(self):
        """Copy the model's output nodes and base force into the FMU's variables."""
        m = self.model
        for q, _, attr in NODE_OUTPUTS + NODE_OUTPUTS_X:
            values, slots = getattr(m, attr), self._node[q]
            for j, dof in enumerate(self._node_dof):
                slots[j] = float(values[dof])
        self.base_reaction_force = getattr(m, BASE_REACTION[2])
        self.base_shear_force = getattr(m, BASE_SHEAR[2])

    def step(self, t: float, h: float) -> None:
        """Advance the model over one communication step under the held base accelerations."""
        self.model.advance(t, h, float(self.base_acceleration), float(self.base_acceleration_x))
