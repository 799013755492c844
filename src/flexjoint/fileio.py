"""Atomic output files and JSON encodings of LTI models.

Every file flexjoint writes goes through :func:`atomic_write_text` (or
:func:`atomic_write_bytes`): the content is written to a temporary file in the
destination directory and moved into place with :func:`os.replace`, so an
interrupted run never leaves a half-written result.
"""

from __future__ import annotations

import json
import math
import os
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any, BinaryIO

import control
import numpy as np

from .lti import as_ss, to_zpk

__all__ = [
    "atomic_open",
    "atomic_write_files",
    "check_output_dir",
    "prepare_output_dir",
    "atomic_write_bytes",
    "atomic_write_json",
    "atomic_write_text",
    "lti_to_dict",
    "json_ready",
]


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


@contextmanager
def atomic_open(path: str | Path) -> Iterator[BinaryIO]:
    """Binary file handle whose content replaces ``path`` only on success.

    Writes go to a temporary file in the destination directory, which is
    flushed, synced and moved into place with :func:`os.replace` when the block
    exits normally; on any exception it is removed and ``path`` is untouched.

    Parameters
    ----------
    path : str or pathlib.Path
        Destination file; its directory must exist.

    Yields
    ------
    BinaryIO
        A writable binary handle on the temporary file.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> p = pathlib.Path(tempfile.mkdtemp()) / "a.bin"
    >>> with atomic_open(p) as fh:
    ...     _ = fh.write(b"xy")
    >>> p.read_bytes()
    b'xy'
    """
    path = Path(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as fh:
            yield fh
            fh.flush()
            os.fsync(fh.fileno())
        os.chmod(tmp, 0o666 & ~_umask())  # mkstemp creates 0600; outputs are ordinary files
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise


def atomic_write_bytes(path: str | Path, data: bytes) -> Path:
    """Write ``data`` to ``path`` atomically (temp file + ``os.replace``),
    creating the parent directory if needed.

    Parameters
    ----------
    path : str or pathlib.Path
        Destination file.
    data : bytes
        The complete new content.

    Returns
    -------
    pathlib.Path
        ``path`` as a :class:`~pathlib.Path`.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> d = pathlib.Path(tempfile.mkdtemp())
    >>> atomic_write_bytes(d / "a.bin", b"xy").read_bytes()
    b'xy'
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with atomic_open(path) as fh:
        fh.write(data)
    return path


def prepare_output_dir(path: str | Path, field: str = "--out") -> Path:
    """Create ``path`` if needed and check that files can be written there,
    before any long computation starts.

    Parameters
    ----------
    path : str or pathlib.Path
        The output directory; created with its parents if missing.
    field : str
        Name of the input reported in the :class:`~flexjoint.errors.InputError`
        raised when ``path`` is a file or not writable (default ``"--out"``).

    Returns
    -------
    pathlib.Path
        The directory, ready for writing.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> prepare_output_dir(pathlib.Path(tempfile.mkdtemp()) / "out").is_dir()
    True
    """
    from .errors import InputError

    out = Path(path)
    if out.exists() and not out.is_dir():
        raise InputError(field, f"{out} exists and is not a directory")
    check_output_dir(out, field)  # an ancestor that is a file is named as such
    try:
        out.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=".flexjoint-probe.", dir=out)
        os.close(fd)
        os.unlink(tmp)
    except OSError as exc:
        raise InputError(field, f"cannot write into {out}: {exc.strerror or exc}") from None
    return out


def check_output_dir(path: str | Path, field: str = "--out") -> Path:
    """Check, without creating anything, that ``path`` can become an output directory.

    For a command's up-front check: a refused input or a failing run then leaves
    no empty folder behind (the directory is created by the writers, at the
    end). ``path`` must be a writable directory, or missing with its nearest
    existing ancestor a writable directory (probed by creating and removing a
    temporary entry there).

    Parameters
    ----------
    path : str or pathlib.Path
        The output directory.
    field : str
        Name of the input reported in the :class:`~flexjoint.errors.InputError`
        (default ``"--out"``).

    Returns
    -------
    pathlib.Path
        ``path`` as a :class:`~pathlib.Path` (not created).

    Raises
    ------
    InputError
        ``path`` or an ancestor exists and is not a directory, or it cannot be written.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> d = pathlib.Path(tempfile.mkdtemp())
    >>> check_output_dir(d / "new" / "out").exists()
    False
    >>> _ = (d / "afile").write_text("x")
    >>> check_output_dir(d / "afile" / "out")  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    flexjoint.errors.InputError: --out: .../afile exists and is not a directory
    """
    from .errors import InputError

    out = Path(path)
    probe = out
    while not probe.exists():
        if probe.parent == probe:
            break
        probe = probe.parent
    if probe.exists() and not probe.is_dir():
        raise InputError(field, f"{probe} exists and is not a directory")
    try:
        tmp = tempfile.mkdtemp(prefix=".flexjoint-probe.", dir=probe)
        os.rmdir(tmp)
    except OSError as exc:
        what = f"{out} (in {probe})" if probe != out else str(out)
        raise InputError(field, f"cannot write into {what}: {exc.strerror or exc}") from None
    return out


def atomic_write_files(out_dir: str | Path, files: dict[str, bytes]) -> dict[str, Path]:
    """Write a set of files into ``out_dir`` as one step, as far as a file
    system allows: every file is first written and synced to a temporary name,
    and only when all are complete are they renamed into place (renames within
    a directory do not fail for lack of space). A target that is a directory
    is refused before anything is written.

    Parameters
    ----------
    out_dir : str or pathlib.Path
        Directory to write into (created if needed, see :func:`prepare_output_dir`).
    files : dict of str to bytes
        File name (relative to ``out_dir``) to its complete content.

    Returns
    -------
    dict of str to pathlib.Path
        File name to the path written.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> d = pathlib.Path(tempfile.mkdtemp())
    >>> sorted(atomic_write_files(d, {"a.txt": b"1", "b.txt": b"2"}))
    ['a.txt', 'b.txt']
    """
    from .errors import InputError

    out = prepare_output_dir(out_dir)
    for name in files:
        if (out / name).is_dir():
            raise InputError("--out", f"{out / name} is a directory; cannot replace it by a file")
    temps: dict[str, str] = {}
    try:
        for name, data in files.items():
            fd, tmp = tempfile.mkstemp(prefix=f".{name}.", suffix=".tmp", dir=out)
            temps[name] = tmp
            with os.fdopen(fd, "wb") as fh:
                fh.write(data)
                fh.flush()
                os.fsync(fh.fileno())
            os.chmod(tmp, 0o666 & ~_umask())
    except BaseException:
        for tmp in temps.values():
            try:
                os.unlink(tmp)
            except FileNotFoundError:
                pass
        raise
    paths = {}
    for name, tmp in temps.items():
        os.replace(tmp, out / name)
        paths[name] = out / name
    return paths


def atomic_write_text(path: str | Path, text: str) -> Path:
    """Write UTF-8 ``text`` atomically.

    Parameters
    ----------
    path : str or pathlib.Path
        Destination file; its parent directory is created if needed.
    text : str
        The complete new content, encoded as UTF-8.

    Returns
    -------
    pathlib.Path
        ``path`` as a :class:`~pathlib.Path`.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> atomic_write_text(pathlib.Path(tempfile.mkdtemp()) / "a.txt", "hi").read_text()
    'hi'
    """
    return atomic_write_bytes(path, text.encode("utf-8"))


def json_ready(obj: Any) -> Any:
    """Convert numpy scalars/arrays, complex numbers and non-finite floats
    into plain JSON values (complex -> ``[re, im]``, NaN/inf -> ``None``).

    Parameters
    ----------
    obj : object
        Nested dicts, lists and tuples of numbers, strings, numpy scalars and
        arrays; dict keys become strings.

    Returns
    -------
    object
        The same structure made of plain Python values that :func:`json.dumps`
        accepts with ``allow_nan=False``.

    Examples
    --------
    >>> json_ready({"a": np.float64(1.5), "b": [1j, float("nan")]})
    {'a': 1.5, 'b': [[0.0, 1.0], None]}
    """
    if isinstance(obj, dict):
        return {str(k): json_ready(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [json_ready(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return json_ready(obj.tolist())
    if isinstance(obj, (bool, np.bool_)):
        return bool(obj)
    if isinstance(obj, (int, np.integer)):
        return int(obj)
    if isinstance(obj, (complex, np.complexfloating)):
        return [json_ready(float(obj.real)), json_ready(float(obj.imag))]
    if isinstance(obj, (float, np.floating)):
        x = float(obj)
        return x if math.isfinite(x) else None
    return obj


def atomic_write_json(path: str | Path, obj: Any) -> Path:
    """Write ``obj`` as indented, strictly valid JSON, atomically.

    Parameters
    ----------
    path : str or pathlib.Path
        Destination file; its parent directory is created if needed.
    obj : object
        Anything :func:`json_ready` accepts.

    Returns
    -------
    pathlib.Path
        ``path`` as a :class:`~pathlib.Path`.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> p = atomic_write_json(pathlib.Path(tempfile.mkdtemp()) / "a.json", {"x": np.inf})
    >>> p.read_text()
    '{\\n  "x": null\\n}\\n'
    """
    text = json.dumps(json_ready(obj), indent=2, allow_nan=False) + "\n"
    return atomic_write_text(path, text)


def lti_to_dict(sys: control.LTI) -> dict[str, Any]:
    """JSON-ready description of a SISO model: ``zpk`` (gain, zeros and poles
    as ``[re, im]`` pairs) and a balanced minimal ``ss`` (A, B, C, D).

    Parameters
    ----------
    sys : control.LTI
        A SISO python-control system.

    Returns
    -------
    dict
        ``{"zpk": {...}, "ss": {"A", "B", "C", "D"}}`` with lists of floats.

    Examples
    --------
    >>> from flexjoint.lti import zpk
    >>> d = lti_to_dict(zpk(2.0, [-1.0], [-2.0, -3.0]))
    >>> d["zpk"]["gain"], d["zpk"]["zeros"], len(d["ss"]["A"])
    (2.0, [[-1.0, 0.0]], 2)
    """
    ss = as_ss(sys)
    return {
        "zpk": to_zpk(sys).to_dict(),
        "ss": {
            "A": ss.A.tolist(),
            "B": ss.B.tolist(),
            "C": ss.C.tolist(),
            "D": ss.D.tolist(),
        },
    }
