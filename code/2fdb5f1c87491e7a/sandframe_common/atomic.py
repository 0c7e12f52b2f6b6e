"""The one atomic file writer: a reader never sees half a file, a failure leaves none.

Used for every file sandframe writes that someone reads back: run results and summaries,
checkpoints, study members and tables, deposit-cache entries, FMUs copied to a worker.
"""

import os
import threading
from collections.abc import Callable
from pathlib import Path


def atomic_write(path: Path, write: Callable[[Path], object], *, make_parents: bool = False) -> Path:
    """``write(tmp)`` to a temporary file beside ``path``, then rename it to ``path``.

    The temporary name keeps ``path``'s suffix (``np.savez`` appends ``.npz`` to any other),
    and is unique per process and thread, so two writers of the same file never share it. A
    failure (a full disk, a read-only folder) removes the temporary file and is raised as an
    OSError naming ``path`` - the file the user asked for - with "(nothing written)".
    """
    path = Path(path)
    tmp = path.with_name(f".{path.name}.{os.getpid()}-{threading.get_ident()}.tmp{path.suffix}")
    try:
        if make_parents:
            path.parent.mkdir(parents=True, exist_ok=True)
        write(tmp)
        os.replace(tmp, path)
    except OSError as err:
        raise OSError(err.errno, f"{err.strerror or err} (nothing written)", str(path)) from err
    finally:
        tmp.unlink(missing_ok=True)
    return path
