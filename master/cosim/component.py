"""One FMU behind fmpy: variable names -> value references, typed errors, always freed.

    with Component(path, "frame", params) as comp:
        comp.set({"base_acceleration": a}, t); comp.do_step(t, h); comp.get(["node4.displacement"])

Leaving the ``with`` block terminates and frees the instance and removes its
unzip folder, whatever happened.
"""

import ast
import re
import shutil
from pathlib import Path

from fmpy import calloc, extract, free, read_model_description
from fmpy.fmi2 import (
    FMU2Slave,
    fmi2CallbackAllocateMemoryTYPE,
    fmi2CallbackFreeMemoryTYPE,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
)

from sandframe_common.errors import ConfigError, SetupError, SimulationError

FMI_STATUS = {0: "ok", 1: "warning", 2: "discard", 3: "error", 4: "fatal", 5: "pending"}


_LOADED_CODE: dict[str, tuple] = {}  # model identifier -> the Python code of the first one loaded


def _code_of(path) -> tuple:
    """The Python sources an FMU carries in resources/ (names and CRCs, from the zip index)."""
    import zipfile

    with zipfile.ZipFile(path) as zf:
        items = zf.infolist()
    return tuple(sorted((i.filename, i.CRC) for i in items if i.filename.startswith("resources/")
                        and i.filename.endswith(".py")))  # fmt: skip


def check_same_code(path, model_identifier: str) -> None:
    """Refuse an FMU whose Python code differs from the one this process already loaded under
    the same model identifier. pythonfmu keeps one interpreter per process and imports the
    slave module once by name, so a second, rebuilt FMU would run with the first one's code
    against its own variable numbering (seen: 'ramp_cycles is not a Real' after the soil FMU
    was rebuilt between two runs of one command). Builds of the same code pass."""
    code = _code_of(path)
    first = _LOADED_CODE.setdefault(model_identifier, code)
    if first != code:
        raise SetupError(
            f"{path}: this process already ran another build of {model_identifier} (its Python code "
            "differs: the FMU was rebuilt since, e.g. by `sandframe build-fmus` or a source edit); pythonfmu "
            "runs one copy of a model's code per process, so this one would run the old code. Run again "
            "in a new process"
        )


class FmuStepError(SimulationError):
    """An FMU refused a call (fmi2Discard, fmi2Error or fmi2Fatal).

    Attributes: ``instance`` (name), ``time_s``, ``status`` ('discard', 'error',
    'fatal'), ``log`` (the FMU's own messages for the call).
    """

    def __init__(self, instance: str, time_s: float | None, status: str, call: str, log: list[str]):
        self.instance, self.time_s, self.status, self.log = instance, time_s, status, log
        at = "" if time_s is None else f" at t = {time_s:.6g} s"
        ours = [w for w in (our_refusal(line, call) for line in log) if w]
        if ours:  # our FMU's own sentence, not pythonfmu's wrapping of it
            super().__init__(f"FMU '{instance}' refused {call}{at}: {'; '.join(ours)}")
            return
        text = "; ".join(log) if log else "(no log message)"
        super().__init__(f"FMU '{instance}' returned {status} from {call}{at}: {text}")


_REFUSAL = re.compile(r"FmuRefusal\((?P<text>'(?:[^'\\]|\\.)*'|\"(?:[^\"\\]|\\.)*\")\)", re.S)


def our_refusal(line: str, call: str) -> str | None:
    """The sentence our FMU refused a call with, out of pythonfmu's log line ("Fatal py exception
    encountered: [call] PyObject_CallMethod FmuRefusal('call: Model: ...')"), or None for
    another line. The call's name before it is dropped (the message names the call)."""
    m = _REFUSAL.search(line)
    if m is None:
        return None
    try:
        text = ast.literal_eval(m["text"])
    except (ValueError, SyntaxError):
        return None
    return text[len(call) + 2 :] if text.startswith(f"{call}: ") else text


class Component:
    """An instantiated co-simulation FMU.

    Parameters
    ----------
    fmu_path : path of the .fmu
    instance_name : name used in messages and logs
    parameters : name -> value (float, int, bool or str), set before initialisation
    """

    def __init__(
        self, fmu_path: Path, instance_name: str, parameters: dict | None = None, start_time: float = 0.0
    ):
        self.start_time = float(start_time)
        self.path = Path(fmu_path)
        self.name = instance_name
        self.parameters = dict(parameters or {})
        self.md = read_model_description(str(self.path))
        self.variables = {v.name: v for v in self.md.modelVariables}
        self.log: list[str] = []
        self._unzip = None
        self._fmu = None
        self._instantiated = False

    # -- lifecycle ---------------------------------------------------------------------------
    def __enter__(self):
        try:
            self.open(self.start_time)
        except BaseException:
            self.close()
            raise
        return self

    def __exit__(self, *exc):
        self.close()
        return False

    def _logger(self, _component, _instance, status, _category, message):
        text = message.decode(errors="replace") if isinstance(message, bytes) else str(message)
        text = text.replace("%%", "%")  # FMI messages are printf formats: ours escape every %
        self.log.append(f"[{FMI_STATUS.get(status, status)}] {text}")

    def _callbacks(self):
        # Our own logger, so each FMU's messages are kept with the instance that sent them.
        cb = fmi2CallbackFunctions()
        cb.logger = fmi2CallbackLoggerTYPE(self._logger)
        cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        cb.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        return cb

    def open(self, start_time: float = 0.0, stop_time: float | None = None) -> None:
        """Unzip, instantiate and initialise the FMU with the parameters (refused parameters raise)."""
        check_same_code(self.path, self.md.coSimulation.modelIdentifier)
        self._unzip = extract(str(self.path))
        self._fmu = FMU2Slave(
            guid=self.md.guid,
            unzipDirectory=self._unzip,
            modelIdentifier=self.md.coSimulation.modelIdentifier,
            instanceName=self.name,
        )
        self._cb = self._callbacks()  # must outlive the instance
        self.call("instantiate", None, lambda: self._fmu.instantiate(loggingOn=True, callbacks=self._cb))
        self._instantiated = True
        self.call(
            "setupExperiment",
            start_time,
            lambda: self._fmu.setupExperiment(startTime=start_time, stopTime=stop_time),
        )
        self.call("enterInitializationMode", start_time, self._fmu.enterInitializationMode)
        self.set(self.parameters, start_time)
        mark = len(self.log)
        self.call("exitInitializationMode", start_time, self._fmu.exitInitializationMode)
        errors = [m for m in self.log[mark:] if m.startswith(("[error]", "[fatal]"))]
        if errors:
            # Our FMUs report bad parameters as an [error] log line at initialisation.
            raise FmuStepError(self.name, start_time, "error", "exitInitializationMode", errors)

    def close(self) -> None:
        """Terminate and free the instance and remove its unzip folder; safe to call twice. An
        instance that never came to be (fmi2Instantiate failed) is neither terminated nor freed."""
        fmu, self._fmu = self._fmu, None
        instantiated, self._instantiated = self._instantiated, False
        if fmu is not None and instantiated and getattr(fmu, "component", None):
            try:
                fmu.terminate()
            except Exception:  # noqa: BLE001 - terminate of a failed instance may fail too
                pass
            try:
                # fmi2FreeInstance only: fmpy's freeInstance() also unloads the shared library,
                # and unloading a pythonfmu binary while its Python objects live on makes the
                # next garbage collection segfault (seen here; cf. FMPy#147, PythonFMU#228).
                # The library stays mapped; deleting its unzip folder is still safe on Linux.
                fmu.fmi2FreeInstance(fmu.component)
            except Exception:  # noqa: BLE001
                pass
        if self._unzip is not None:
            shutil.rmtree(self._unzip, ignore_errors=True)
            self._unzip = None

    @property
    def fmi(self):
        """The fmpy FMU2Slave behind this component, for FMI calls the wrapper has no method for
        (wrap them in :meth:`call` to get the typed error and the FMU's log)."""
        return self._fmu

    @property
    def unzip_directory(self):
        """The folder the FMU is unzipped into while it is open (None when closed)."""
        return self._unzip

    # -- calls -------------------------------------------------------------------------------
    def call(self, what: str, time_s, fn):
        """Run one FMI call ``fn()`` (named ``what``, at ``time_s``); a refusal raises
        FmuStepError with the status and the FMU's own log lines for that call."""
        mark = len(self.log)
        try:
            return fn()
        except Exception as err:  # fmpy raises FMICallException with .status
            status = FMI_STATUS.get(getattr(err, "status", 3), "error")
            raise FmuStepError(self.name, time_s, status, what, self.log[mark:] or [str(err)]) from err

    def vr(self, names):
        """Value references of the named variables (an unknown name is refused with the list)."""
        try:
            return [self.variables[n].valueReference for n in names]
        except KeyError as err:
            raise ConfigError(
                f"FMU '{self.name}' ({self.path.name}) has no variable {err.args[0]!r}; "
                f"it has: {', '.join(sorted(self.variables))}"
            ) from None

    def set(self, values: dict, time_s: float | None = None) -> None:
        """Set variables by name (Real, Integer, Boolean or String, as the FMU declares them)."""
        by_type: dict[str, tuple[list, list]] = {}
        for name, value in values.items():
            var = self.variables.get(name)
            if var is None:
                self.vr([name])
            by_type.setdefault(var.type, ([], []))
            by_type[var.type][0].append(var.valueReference)
            by_type[var.type][1].append(value)
        setters = {
            "Real": (self._fmu.setReal, float),
            "Integer": (self._fmu.setInteger, int),
            "Boolean": (self._fmu.setBoolean, bool),
            "String": (self._fmu.setString, str),
        }
        for typ, (vrs, vals) in by_type.items():
            setter, conv = setters[typ]
            self.call(f"set{typ}", time_s, lambda s=setter, r=vrs, v=vals, c=conv: s(r, [c(x) for x in v]))

    def set_real(self, vrs, values, time_s: float | None = None) -> None:
        """fmi2SetReal by value references (the hot path: no name look-up)."""
        self.call("setReal", time_s, lambda: self._fmu.setReal(vrs, values))

    def get_real(self, vrs, time_s: float | None = None) -> list[float]:
        """fmi2GetReal by value references."""
        return self.call("getReal", time_s, lambda: self._fmu.getReal(vrs))

    def outputs(self) -> list[str]:
        """Names of the FMU's output variables, in modelDescription order."""
        return [v.name for v in self.md.modelVariables if v.causality == "output"]

    def get_integer(self, names) -> list[int]:
        """Integer values of the named variables."""
        return [int(v) for v in self.call("getInteger", None, lambda: self._fmu.getInteger(self.vr(names)))]

    def get_string(self, names) -> list[str]:
        """String values of the named variables."""
        values = self.call("getString", None, lambda: self._fmu.getString(self.vr(names)))
        return [v.decode() if isinstance(v, bytes) else str(v) for v in values]

    def get(self, names) -> list[float]:
        """Real values of the named variables."""
        return self.get_real(self.vr(names))

    def state_bytes(self) -> bytes:
        """The instance's serialized FMI state (fmi2GetFMUstate + fmi2SerializeFMUstate)."""
        state = self.call("getFMUstate", None, self._fmu.getFMUstate)
        try:
            return bytes(self.call("serializeFMUstate", None, lambda: self._fmu.serializeFMUstate(state)))
        finally:
            self._fmu.freeFMUstate(state)

    def set_state_bytes(self, blob: bytes) -> None:
        """Restore a serialized FMI state (fmi2DeSerializeFMUstate + fmi2SetFMUstate)."""
        state = self.call("deSerializeFMUstate", None, lambda: self._fmu.deSerializeFMUstate(blob))
        try:
            self.call("setFMUstate", None, lambda: self._fmu.setFMUstate(state))
        finally:
            self._fmu.freeFMUstate(state)

    def do_step(self, t: float, h: float) -> None:
        """fmi2DoStep from ``t`` over ``h`` [s]; a refusal raises FmuStepError with the FMU's log."""
        self.call("doStep", t, lambda: self._fmu.doStep(currentCommunicationPoint=t, communicationStepSize=h))
