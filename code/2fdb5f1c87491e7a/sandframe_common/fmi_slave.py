"""The pythonfmu base of both FMUs: parameters from a table, every callback guarded.

pythonfmu 0.7 has two reference-count faults that crash hosts (read in its
``PySlaveInstance.cpp``; both reproduced here):

1. ``findClass`` takes the slave module's ``__dict__`` with ``PyModule_GetDict`` (a borrowed
   reference) and later ``Py_DECREF``s it, once per fmi2Instantiate. The module's globals are
   then freed while still in use - seen as "corrupted double-linked list" at host exit once a
   numba ``cache=True`` function was compiled or loaded inside the FMU (the soil FMU; the
   frame FMU, which uses no numba, escaped). Each instance therefore gives pythonfmu the
   reference it takes back (:func:`_give_reference`).
2. Any Python exception becomes fmi2Fatal through ``handle_py_exception``, which releases the
   instance, its class and its log queue, and fmi2FreeInstance releases them again: a later
   garbage collection or the free itself then crashes. A Python slave cannot return
   fmi2Error at all. So no callback here lets an exception escape by accident: expected
   refusals of a step are fmi2Discard with an [error] log line; where only a non-OK status
   will do (a refused parameter at exitInitializationMode, an unknown value reference, a
   fixed parameter set after initialisation) :meth:`GuardedSlave._refuse` gives the extra
   references first and then raises, so the host sees fmi2Fatal and nothing is freed twice.

The references are given as bare reference counts (``Py_IncRef``), not by keeping the objects
in a list: a list would still point at them after pythonfmu took its count back, and the
garbage collector would later walk into a freed object (seen here as a segfault in a GC pass).
"""

import ctypes
import io
import math
import sys

import numpy as np
from pythonfmu import Boolean, Fmi2Causality, Fmi2Slave, Fmi2Variability, Integer, Real, String
from pythonfmu.enums import Fmi2Status


def _give_reference(obj) -> None:
    """One more reference to ``obj``, owned by nobody: pythonfmu 0.7 releases it later."""
    ctypes.pythonapi.Py_IncRef(ctypes.py_object(obj))


_TYPES = {"Real": Real, "Integer": Integer, "Boolean": Boolean, "String": String}


class FmuRefusal(RuntimeError):
    """Raised on purpose to make pythonfmu return fmi2Fatal (see the module docstring)."""


def printf_safe(text) -> str:
    """A message as FMI's logger takes it: a printf format (fmi2CallbackLogger's message), so
    every '%' - a user's value may hold '%s%n' - is doubled; hosts print it back as one."""
    return str(text).replace("%", "%%")


def communication_tolerance(t: float, h: float) -> float:
    """How far a doStep's current time may lie from the end of the last step [s]: hosts that
    count time in integer nanoseconds or add h repeatedly differ from t0 + k h by round-off."""
    return 1e-6 * h + 1e-12 * max(1.0, abs(t))


class GuardedSlave(Fmi2Slave):
    """Subclasses set ``parameters`` (a table of :class:`sandframe_common.params.Param`), and
    implement ``build_model(values)``, ``step(t, h)`` (transactional: on an exception the
    model is back at the step start) and ``publish()``."""

    parameters: tuple = ()

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        module = sys.modules.get(type(self).__module__)
        if module is not None:
            _give_reference(module.__dict__)  # fault 1 of the module docstring
        self.model = None
        self.init_error = ""
        self._initialized = False
        self._t_next = None
        par = dict(causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed)
        for p in self.parameters:
            setattr(self, p.name, p.fmi_default)
            self.register_variable(_TYPES[p.fmi_type](p.name, description=p.description, **par))

    # -- refusals ----------------------------------------------------------------------------
    def log(self, msg, status=Fmi2Status.ok, category=None, debug=None):
        """Every message to the host's logger goes through here, '%' escaped (printf_safe)."""
        super().log(printf_safe(msg), status, category)

    def _refuse(self, call: str, message: str):
        """Make pythonfmu return fmi2Fatal with ``message``, safely.

        The message travels in the exception (pythonfmu logs its repr with the fatal status),
        not in the log queue: pythonfmu flushes the queue through the host's logger callback
        while the exception is still set, and a Python host (fmpy's ctypes callback) must not
        be entered in that state. Messages still queued are folded into the exception."""
        pending = [m.msg for m in self.log_queue]
        self.log_queue.clear()
        for obj in (self, type(self), self.log_queue):  # fault 2 of the module docstring
            _give_reference(obj)
        raise FmuRefusal(printf_safe("; ".join([*pending, f"{call}: {message}"])))

    def _check_refs(self, call: str, vrs, kind, setting: bool = False) -> None:
        for vr in vrs:
            var = self.vars.get(vr)
            if var is None:
                self._refuse(call, f"{self.modelName}: no variable has value reference {vr}")
            if not isinstance(var, kind):
                self._refuse(
                    call, f"{self.modelName}: {var.name} (value reference {vr}) is not a {kind.__name__}"
                )
            if setting:
                fixed = var.variability in (Fmi2Variability.fixed, Fmi2Variability.constant)
                if var.causality == Fmi2Causality.output or (fixed and self._initialized):
                    self._refuse(
                        call,
                        f"{self.modelName}: {var.name} cannot be set now: "
                        + (
                            "it is an output"
                            if var.causality == Fmi2Causality.output
                            else "it is a fixed parameter and the FMU is initialised (set it before "
                            "exitInitializationMode, or instantiate anew)"
                        ),
                    )

    def _get(self, call, vrs, kind, parent):
        try:
            self._check_refs(call, vrs, kind)
            return parent(self, vrs)
        except FmuRefusal:
            raise
        except Exception as err:  # noqa: BLE001 - every failure must reach the host as a status
            self._refuse(call, f"{self.modelName}: {type(err).__name__}: {err}")

    def _set(self, call, vrs, values, kind, parent):
        try:
            self._check_refs(call, vrs, kind, setting=True)
            parent(self, vrs, values)
        except FmuRefusal:
            raise
        except Exception as err:  # noqa: BLE001
            self._refuse(call, f"{self.modelName}: {type(err).__name__}: {err}")

    def get_real(self, vrs):
        """fmi2GetReal, guarded (an exception becomes a refusal, never a crash)."""
        return self._get("getReal", vrs, Real, Fmi2Slave.get_real)

    def get_integer(self, vrs):
        """fmi2GetInteger, guarded."""
        return self._get("getInteger", vrs, Integer, Fmi2Slave.get_integer)

    def get_boolean(self, vrs):
        """fmi2GetBoolean, guarded."""
        return self._get("getBoolean", vrs, Boolean, Fmi2Slave.get_boolean)

    def get_string(self, vrs):
        """fmi2GetString, guarded."""
        return self._get("getString", vrs, String, Fmi2Slave.get_string)

    def set_real(self, vrs, values):
        """fmi2SetReal, guarded (a fixed parameter after initialisation is refused)."""
        self._set("setReal", vrs, values, Real, Fmi2Slave.set_real)

    def set_integer(self, vrs, values):
        """fmi2SetInteger, guarded."""
        self._set("setInteger", vrs, values, Integer, Fmi2Slave.set_integer)

    def set_boolean(self, vrs, values):
        """fmi2SetBoolean, guarded."""
        self._set("setBoolean", vrs, values, Boolean, Fmi2Slave.set_boolean)

    def set_string(self, vrs, values):
        """fmi2SetString, guarded."""
        self._set("setString", vrs, values, String, Fmi2Slave.set_string)

    # -- lifecycle ---------------------------------------------------------------------------
    def setup_experiment(self, start_time, stop_time=None, tolerance=None):
        """fmi2SetupExperiment: the first doStep must start at ``start_time``."""
        self._t_next = float(start_time)

    def parameter_values(self) -> dict:
        """The current value of every declared parameter, by name."""
        return {p.name: getattr(self, p.name) for p in self.parameters}

    def exit_initialization_mode(self):
        """Build the model from the parameters; a failure is logged and refused (fmi2Fatal)."""
        try:
            self.model = self.build_model(self.parameter_values())
            self.publish()
        except BaseException as err:  # noqa: BLE001 - bad parameters, settling failures, Ctrl-C
            self.model = None
            self.init_error = f"{self.modelName}: cannot initialise: {err}"
            self._refuse("exitInitializationMode", self.init_error)
        self._initialized = True

    def do_step(self, current_time, step_size):
        """fmi2DoStep: checked time and step, transactional model step; False (fmi2Discard) on refusal."""
        try:
            if self.model is None:
                self.log(self.init_error or f"{self.modelName}: not initialised", Fmi2Status.error)
                return False
            t, h = float(current_time), float(step_size)
            if not math.isfinite(t):  # NaN compares false: it slipped past the check below
                self.log(f"{self.modelName}: doStep at t = {t!r} s is not allowed: expected a finite time",
                         Fmi2Status.error)  # fmt: skip
                return False
            if not (math.isfinite(h) and h > 0.0):
                self.log(
                    f"{self.modelName}: step size {h!r} s is not allowed: expected > 0", Fmi2Status.error
                )
                return False
            if self._t_next is not None and abs(t - self._t_next) > communication_tolerance(t, h):
                self.log(
                    f"{self.modelName}: doStep at t = {t!r} s is not allowed: expected the end of the last "
                    f"step, t = {self._t_next!r} s (this FMU steps forward without gaps or repeats)",
                    Fmi2Status.error,
                )
                return False
            self.step(t, h)
        except BaseException as err:  # noqa: BLE001 - Ctrl-C included: the step is refused, state kept
            why = (
                "interrupted (Ctrl-C or SIGTERM reached the host)"
                if isinstance(err, KeyboardInterrupt)
                else err
            )
            msg = f"{self.modelName}: step [{current_time:.6g}, +{step_size:.6g}] s refused: {why}"
            self.log(msg, Fmi2Status.error)
            return False
        self.publish()
        self._t_next = t + h
        return True

    def terminate(self):
        """fmi2Terminate: nothing to release (the model is freed with the instance)."""
        pass

    # -- the whole state (fmi2Get/SetFMUstate, fmi2(De)SerializeFMUstate) -------------------------
    # The state is a dict of copies: the model's get_state() (grains, contact history, base,
    # clock, outputs; the frame's Newmark state), the inputs' values and the next expected
    # communication point. Serialised as an .npz archive (no pickle: a host's bytes are data).
    def _inputs(self) -> list[str]:
        return [v.name for v in self.vars.values() if v.causality == Fmi2Causality.input]

    def _get_fmu_state(self):
        try:
            return {
                "model": None if self.model is None else self.model.get_state(),
                "inputs": {name: float(getattr(self, name)) for name in self._inputs()},
                "t_next": self._t_next,
            }
        except Exception as err:  # noqa: BLE001
            self._refuse("getFMUstate", f"{self.modelName}: {type(err).__name__}: {err}")

    def _set_fmu_state(self, state):
        try:
            if not isinstance(state, dict) or "_invalid" in state:
                why = state.get("_invalid", "not a state") if isinstance(state, dict) else "not a state"
                raise ValueError(f"the FMU state cannot be used: {why}")
            if (state["model"] is None) != (self.model is None):
                raise ValueError("the FMU state and this instance are not both initialised")
            if self.model is not None:
                self.model.set_state(state["model"])
            for name, value in state["inputs"].items():
                setattr(self, name, float(value))
            self._t_next = state["t_next"]
            if self.model is not None:
                self.publish()
        except FmuRefusal:
            raise
        except Exception as err:  # noqa: BLE001
            self._refuse("setFMUstate", f"{self.modelName}: {type(err).__name__}: {err}")

    @staticmethod
    def _fmu_state_to_bytes(state) -> bytes:
        flat = {"t_next": np.array(np.nan if state["t_next"] is None else state["t_next"])}
        for name, value in state["inputs"].items():
            flat[f"inputs/{name}"] = np.array(value)
        if state["model"] is not None:
            for key, value in state["model"].items():
                flat[f"model/{key}"] = np.asarray(value)
        buf = io.BytesIO()
        np.savez(buf, **flat)
        return buf.getvalue()

    @staticmethod
    def _fmu_state_from_bytes(data: bytes):
        # Never raises (a static method has no instance to refuse with): bad bytes become a
        # state that _set_fmu_state refuses with the reason.
        try:
            with np.load(io.BytesIO(bytes(data)), allow_pickle=False) as arc:
                flat = {k: arc[k] for k in arc.files}
            model = {k[6:]: _scalar(v) for k, v in flat.items() if k.startswith("model/")}
            t_next = float(flat["t_next"])
            return {
                "model": model or None,
                "inputs": {k[7:]: float(v) for k, v in flat.items() if k.startswith("inputs/")},
                "t_next": None if math.isnan(t_next) else t_next,
            }
        except Exception as err:  # noqa: BLE001
            if "pickle" in str(err).lower():  # numpy's advice to unpickle: never ours to give
                return {"_invalid": "the bytes are not a state this FMU wrote (damaged or foreign)"}
            return {"_invalid": f"{type(err).__name__}: {err}"}


def _scalar(a: np.ndarray):
    """0-d arrays back to Python numbers (the models keep scalars as floats and ints)."""
    return a.item() if a.ndim == 0 else a
