"""sandframe: a cracked concrete structure on a sand deposit shaken at its base, as two FMI 2.0
co-simulation FMUs (a 2D DEM deposit and a Newmark frame) stepped by an fmpy master.

The public Python API; every ``sandframe`` command calls it::

    import sandframe
    result = sandframe.run("example2_frame_surface")      # a shipped scene, a .toml path or a dict
    result.to_dataframe()                                   # time_s index, one column per signal
    result.summary["frequencies_hz"]

See the documentation's API reference for each function. The implementation lives in
``master`` (the co-simulation master), ``soil_fmu`` and ``frame_fmu`` (the physics cores).
"""

from master import api as _api
from master.api import *  # noqa: F403 - the API is master.api's __all__, named once there
from sandframe_common.errors import ConfigError, SandframeError, SetupError

__all__ = [*_api.__all__, "ConfigError", "SandframeError", "SetupError"]
