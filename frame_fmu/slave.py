"""pythonfmu adapter: the CrackedFrame co-simulation FMU over :class:`frame_fmu.model.FrameModel`.

``__init__`` runs at build time, at every instantiate and at reset: it only
registers variables. The model is built in ``exit_initialization_mode``.
The build copies this file under a unique module name (several FMUs share one
interpreter under fmpy), so imports here are absolute.

Output nodes: the FMU has ``N_OUTPUT_NODES`` output nodes (fixed when it is built,
default 4). Node j (1-based) is the chain DOF ceil(j n_dof / N_OUTPUT_NODES), so
the last node is always the top; ``nodeJ.height_m`` (local) says where it is.
"""

import json
import math
import os

from pythonfmu import DefaultExperiment, Fmi2Causality, Fmi2Slave, Fmi2Variability, Integer, Real, String
from pythonfmu.enums import Fmi2Initial, Fmi2Status

LAYOUT_FILE = "frame_layout.json"
DEFAULT_OUTPUT_NODES = 4


def _read_layout(resources) -> int:
    try:
        with open(os.path.join(resources or "", LAYOUT_FILE)) as fh:
            return int(json.load(fh)["output_nodes"])
    except (OSError, ValueError, KeyError):
        return DEFAULT_OUTPUT_NODES


def _floats(name: str, text: str) -> list[float]:
    try:
        return [float(x) for x in str(text).replace(";", ",").split(",") if x.strip()]
    except ValueError as err:
        raise ValueError(f"{name} = {text!r} is not allowed: expected comma-separated numbers") from err


class CrackedFrame(Fmi2Slave):
    author = "sandframe"
    # The paper's 3 s at a 1 ms communication step.
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=3.0, step_size=1e-3)
    description = (
        "Cracked column or multi-storey lumped-mass frame (axial), fracture-mechanics crack "
        "spring, Rayleigh damping, Newmark average acceleration; input: base acceleration"
    )

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.n_out = _read_layout(self.resources)
        self.model = None
        self.init_error = ""
        # Parameters (SI units; see descriptions).
        self.structure_kind = "frame"
        self.youngs_modulus_pa = 32_164_195.1e3
        self.poisson = 0.2
        self.section_width_m = 0.6
        self.section_depth_m = 0.6
        self.column_length_m = 3.0
        self.column_density_kg_m3 = 2500.0
        self.column_elements = 10
        self.column_crack_depth_ratio = 0.0
        self.column_crack_element = 0
        self.column_top_mass_kg = 0.0
        self.storey_heights_m = "3,3,3,3"
        self.floor_masses_kg = "95000,90000,90000,90000"
        self.columns_per_storey = 2
        self.storey_crack_depth_ratios = "0"
        self.damping_kind = "modal"
        self.damping_ratio = 0.05
        self.damping_mode_i = 1
        self.damping_mode_j = 2
        self.rayleigh_beta_mass_1_s = 0.0
        self.rayleigh_beta_stiffness_s = 0.0
        self.max_internal_step_s = 0.0
        self.base_acceleration = 0.0
        self.base_reaction_force = 0.0
        self._disp = [0.0] * self.n_out
        self._vel = [0.0] * self.n_out
        self._acc = [0.0] * self.n_out
        self._height = [0.0] * self.n_out
        self._freq = [0.0] * self.n_out
        self._node_dof = list(range(self.n_out))

        par = dict(causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed)
        for name, kind, desc in (
            ("structure_kind", String, "'frame' (lumped floors) or 'column' (N axial elements)"),
            ("youngs_modulus_pa", Real, "Young's modulus of the columns [Pa]"),
            ("poisson", Real, "Poisson's ratio of concrete (eq 8) [-], 0 <= poisson < 0.5"),
            ("section_width_m", Real, "column section width [m]"),
            ("section_depth_m", Real, "column section depth h, the crack's h in eq 8 [m]"),
            ("column_length_m", Real, "column: length L [m]"),
            ("column_density_kg_m3", Real, "column: density, lumped mass rho A L / N per node [kg/m3]"),
            ("column_elements", Integer, "column: number of axial elements N [-]"),
            ("column_crack_depth_ratio", Real, "column: crack depth ratio a/h, 0 = intact, < 1 [-]"),
            (
                "column_crack_element",
                Integer,
                "column: element holding the crack, 0 = at the clamped base [-]",
            ),
            ("column_top_mass_kg", Real, "column: extra mass lumped at the top [kg]"),
            ("storey_heights_m", String, "frame: storey heights, comma-separated, bottom first [m]"),
            ("floor_masses_kg", String, "frame: lumped floor masses, comma-separated, bottom first [kg]"),
            ("columns_per_storey", Integer, "frame: columns per storey, acting in parallel [-]"),
            (
                "storey_crack_depth_ratios",
                String,
                "frame: crack depth ratio a/h of each storey's columns, comma-separated or one for all [-]",
            ),
            ("damping_kind", String, "'modal' (ratio on two modes), 'rayleigh' (coefficients) or 'none'"),
            ("damping_ratio", Real, "modal damping ratio zeta on modes i and j [-]"),
            ("damping_mode_i", Integer, "first mode (1-based) that gets damping_ratio [-]"),
            ("damping_mode_j", Integer, "second mode (1-based) that gets damping_ratio [-]"),
            (
                "rayleigh_beta_mass_1_s",
                Real,
                "Rayleigh mass coefficient beta1 (damping_kind='rayleigh') [1/s]",
            ),
            (
                "rayleigh_beta_stiffness_s",
                Real,
                "Rayleigh stiffness coefficient beta2 (damping_kind='rayleigh') [s]",
            ),
            (
                "max_internal_step_s",
                Real,
                "largest Newmark step inside a doStep, 0 = one step per doStep [s]",
            ),
        ):
            self.register_variable(kind(name, description=desc, **par))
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
        for j in range(self.n_out):
            tag = f"node{j + 1}"
            self.register_variable(
                Real(
                    f"{tag}.displacement",
                    description=(f"output node {j + 1}: vertical displacement relative to the base [m]"),
                    getter=lambda j=j: self._disp[j],
                    **out,
                ),
                nested=False,
            )
            self.register_variable(
                Real(
                    f"{tag}.velocity",
                    description=(f"output node {j + 1}: vertical velocity relative to the base [m/s]"),
                    getter=lambda j=j: self._vel[j],
                    **out,
                ),
                nested=False,
            )
            self.register_variable(
                Real(
                    f"{tag}.acceleration",
                    description=(f"output node {j + 1}: absolute vertical acceleration [m/s2]"),
                    getter=lambda j=j: self._acc[j],
                    **out,
                ),
                nested=False,
            )
        self.register_variable(
            Real(
                "base_reaction_force",
                description=(
                    "dynamic vertical force of the base on the structure, sum m_i a_i (gravity excluded) [N]"
                ),
                **out,
            )
        )
        local = dict(
            causality=Fmi2Causality.local, variability=Fmi2Variability.fixed, initial=Fmi2Initial.calculated
        )
        for j in range(self.n_out):
            self.register_variable(
                Real(
                    f"node{j + 1}.height_m",
                    description=(f"output node {j + 1}: height above the base [m]"),
                    getter=lambda j=j: self._height[j],
                    **local,
                ),
                nested=False,
            )
            self.register_variable(
                Real(
                    f"frequency_mode{j + 1}_hz",
                    description=(
                        f"natural frequency of mode {j + 1} (0 if the structure has fewer modes) [Hz]"
                    ),
                    getter=lambda j=j: self._freq[j],
                    **local,
                ),
                nested=False,
            )

    # -- lifecycle -------------------------------------------------------------------------
    def structure_config(self):
        from frame_fmu.config import (
            ColumnConfig,
            Crack,
            Damping,
            FrameConfig,
            Section,
            Storey,
            StructureConfig,
        )

        section = Section(
            width_m=self.section_width_m,
            depth_m=self.section_depth_m,
            youngs_modulus_pa=self.youngs_modulus_pa,
            poisson=self.poisson,
        )
        cracks = ()
        if self.column_crack_depth_ratio != 0.0:
            cracks = (
                Crack(depth_ratio=self.column_crack_depth_ratio, element=int(self.column_crack_element)),
            )
        column = ColumnConfig(
            length_m=self.column_length_m,
            section=section,
            density_kg_m3=self.column_density_kg_m3,
            n_elements=int(self.column_elements),
            cracks=cracks,
            top_mass_kg=self.column_top_mass_kg,
        )
        heights = _floats("storey_heights_m", self.storey_heights_m)
        masses = _floats("floor_masses_kg", self.floor_masses_kg)
        ratios = _floats("storey_crack_depth_ratios", self.storey_crack_depth_ratios)
        if len(masses) != len(heights):
            raise ValueError(
                f"floor_masses_kg = {self.floor_masses_kg!r} is not allowed: expected "
                f"{len(heights)} values, one per storey_heights_m entry"
            )
        if len(ratios) == 1:
            ratios = ratios * len(heights)
        if len(ratios) != len(heights):
            raise ValueError(
                f"storey_crack_depth_ratios = {self.storey_crack_depth_ratios!r} is not "
                f"allowed: expected 1 or {len(heights)} values"
            )
        storeys = tuple(
            Storey(
                height_m=h,
                floor_mass_kg=m,
                n_columns=int(self.columns_per_storey),
                section=section,
                crack_depth_ratio=r,
            )
            for h, m, r in zip(heights, masses, ratios, strict=True)
        )
        damping = Damping(
            kind=self.damping_kind,
            ratio=self.damping_ratio,
            mode_i=int(self.damping_mode_i),
            mode_j=int(self.damping_mode_j),
            beta_mass_1_s=self.rayleigh_beta_mass_1_s,
            beta_stiffness_s=self.rayleigh_beta_stiffness_s,
        )
        return StructureConfig(
            kind=self.structure_kind,
            column=column,
            frame=FrameConfig(storeys=storeys),
            damping=damping,
            max_step_s=self.max_internal_step_s,
        )

    def exit_initialization_mode(self):
        from frame_fmu.model import FrameModel

        try:
            self.model = FrameModel(self.structure_config())
        except ValueError as err:
            # Raising here would reach pythonfmu 0.7 as fmi2Fatal, and that path corrupts the
            # interpreter (a later garbage collection segfaults, seen here). So: log the error,
            # keep no model, and discard every doStep with the same message.
            self.init_error = f"CrackedFrame: bad parameter: {err}"
            self.log(self.init_error, Fmi2Status.error)
            return
        n = self.model.n_dof
        self._node_dof = [max(0, math.ceil((j + 1) * n / self.n_out) - 1) for j in range(self.n_out)]
        freq = self.model.modal.frequency_hz
        for j in range(self.n_out):
            self._height[j] = float(self.model.chain.height_m[self._node_dof[j]])
            self._freq[j] = float(freq[j]) if j < freq.size else 0.0
        self._publish()

    def _publish(self):
        m = self.model
        x, v, a = m.displacement_m, m.velocity_m_s, m.acceleration_m_s2
        for j, dof in enumerate(self._node_dof):
            self._disp[j] = float(x[dof])
            self._vel[j] = float(v[dof])
            self._acc[j] = float(a[dof])
        self.base_reaction_force = m.base_reaction_n

    def do_step(self, current_time, step_size):
        if self.model is None:
            self.log(self.init_error or "CrackedFrame: not initialised", Fmi2Status.error)
            return False
        try:
            self.model.advance(current_time, step_size, float(self.base_acceleration))
        except ValueError as err:
            # pythonfmu 0.7 turns an exception into fmi2Fatal; a refused input is not fatal:
            # log it as an error and return fmi2Discard, leaving the state at the step start.
            self.log(f"CrackedFrame: {err}", Fmi2Status.error)
            return False
        self._publish()
        return True
