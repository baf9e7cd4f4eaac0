"""The command-line layer shared by every creaselab command.

Implements the contract of ``shared/CONVENTIONS.md``:

* ``--json`` prints exactly one JSON object on stdout; logs and progress go to
  stderr;
* ``--out DIR`` writes files there (created if missing, never overwriting an input
  nor a file creaselab did not write);
* exit codes 0 (success), 2 (bad input), 3 (no trustworthy result); on any
  non-zero exit one ``error:`` line on stderr, no traceback unless ``--debug``, and
  with ``--json`` the object ``{"error": "...", "exit_code": N}`` on stdout.

A command is a function ``handler(args, out) -> dict`` run by :func:`run`; it
raises :class:`InputError` or :class:`AnalysisError` to fail.
"""

from __future__ import annotations

import argparse
import json
import logging
import os
import re
import signal
import sys
import time
from collections.abc import Callable, Iterable, Sequence
from pathlib import Path

from .provenance import software
from .results import atomic_write_bytes, atomic_write_text, dumps

__all__ = [
    "CommandError",
    "InputError",
    "AnalysisError",
    "ArgumentParser",
    "OutputDir",
    "make_parser",
    "run",
    "add_pattern_args",
    "positive_float",
    "positive_int",
    "run_key",
    "stamp",
]

EXIT_OK, EXIT_INPUT, EXIT_ANALYSIS = 0, 2, 3
MANIFEST = ".creaselab-manifest.json"
# the temporary names of atomic_write_bytes (mkstemp: 8 random characters) and write_with
_STALE_TMP = re.compile(r"\.(.+)\.[A-Za-z0-9_]{8}\.tmp")
_STALE_PARTIAL = re.compile(r"\.(.+)\.partial(\.[^.]*)?")

log = logging.getLogger("creaselab")


class CommandError(Exception):
    """A failure reported to the user as an ``error:`` line.

    Parameters
    ----------
    message : str
    result : dict, optional
        A partial result (e.g. a batch where some items failed); with ``--json`` it
        is printed with ``error`` and ``exit_code`` added.
    """

    exit_code = EXIT_ANALYSIS

    def __init__(self, message: str, result: dict | None = None):
        super().__init__(message)
        self.result = result


class InputError(CommandError):
    """Bad input: unreadable file, wrong format, invalid flag value (exit 2)."""

    exit_code = EXIT_INPUT


class AnalysisError(CommandError):
    """The analysis ran but gave no trustworthy result (exit 3)."""

    exit_code = EXIT_ANALYSIS


class ArgumentParser(argparse.ArgumentParser):
    """argparse that raises :class:`InputError` instead of printing usage and exiting."""

    def error(self, message):  # noqa: D102 - argparse API
        raise InputError(f"{message} (see {self.prog} --help)")


def positive_float(text: str) -> float:
    """argparse type: a finite number > 0."""
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not (v > 0 and v < float("inf")):
        raise argparse.ArgumentTypeError(f"expected a finite positive number, got {text!r}")
    return v


def positive_int(text: str) -> int:
    """argparse type: an integer >= 1."""
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer, got {text!r}") from None
    if v < 1:
        raise argparse.ArgumentTypeError(f"expected an integer >= 1, got {text!r}")
    return v


def finite_float(text: str) -> float:
    """argparse type: a finite number."""
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if v != v or v in (float("inf"), float("-inf")):
        raise argparse.ArgumentTypeError(f"expected a finite number, got {text!r}")
    return v


def make_parser(prog: str, description: str) -> ArgumentParser:
    """A parser with the flags every command shares (--json, --out, --debug, --quiet)."""
    # no abbreviations: ``--jso`` would be taken for --json by argparse but not by run()'s
    # own check for a JSON error object
    p = ArgumentParser(prog=prog, description=description, allow_abbrev=False)
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    p.add_argument("--out", metavar="DIR", type=Path, help="write result files into DIR")
    p.add_argument("--debug", action="store_true", help="show tracebacks and debug logs")
    p.add_argument("--quiet", action="store_true", help="only errors on stderr")
    return p


def add_pattern_args(p: argparse.ArgumentParser, required: bool = False) -> None:
    """The pattern flags --N --l-mm --w-mm --t-mm (``shared/CONVENTIONS.md``)."""
    p.add_argument("--N", type=positive_int, required=required, help="number of transverse creases")
    p.add_argument("--l-mm", type=positive_float, required=required, help="face length l, mm")
    p.add_argument("--w-mm", type=positive_float, required=required, help="face width w, mm")
    p.add_argument("--t-mm", type=positive_float, default=0.1, help="sheet thickness, mm (0.1)")


class OutputDir:
    """The ``--out`` folder: created on demand; refuses to overwrite inputs or
    files that creaselab did not write there (a manifest lists the files it wrote).

    Parameters
    ----------
    path : Path or None
        None disables writing (every write is then a no-op returning None).
    inputs : iterable of path
        Files that must never be overwritten.
    """

    def __init__(self, path: Path | None, inputs: Iterable = ()):
        self.root = None if path is None else Path(path)
        self.started = time.perf_counter()  # the command's start: OutputDir is made first
        self._inputs = {self._key(p) for p in inputs}
        self._written: list[str] = []
        if self.root is not None:
            if self.root.exists() and not self.root.is_dir():
                raise InputError(f"--out {self.root} exists and is not a folder")
            if self._key(self.root) in self._inputs:
                raise InputError(f"--out {self.root} is an input")
            try:
                self.root.mkdir(parents=True, exist_ok=True)
            except OSError as exc:
                raise InputError(f"cannot create --out folder {self.root}: {exc.strerror}") from None
            if not os.access(self.root, os.W_OK | os.X_OK):
                raise InputError(f"--out folder {self.root} is not writable")
            self._owned = set(self._read_manifest())
            self._sweep_stale()

    @staticmethod
    def _key(p) -> str:
        return os.path.realpath(os.fspath(p))

    def _sweep_stale(self) -> None:
        """Remove temporary files that an earlier run, killed outright (SIGKILL,
        power loss) before it could clean up, left in this folder.

        Only names of the two forms creaselab itself writes are touched: the
        ``.NAME.XXXXXXXX.tmp`` of :func:`~accordion.results.atomic_write_bytes` and
        the ``.STEM.partial.EXT`` of :meth:`write_with`, and only for ``NAME`` in the
        manifest or the manifest itself.  The finished files beside them are complete
        (they were renamed into place), so nothing a user had is lost.
        """
        owned = self._owned | {MANIFEST}
        stems = {Path(n).stem for n in owned}
        for p in self.root.iterdir():
            m = _STALE_TMP.fullmatch(p.name)
            stale = (m is not None and m.group(1) in owned) or (
                (m := _STALE_PARTIAL.fullmatch(p.name)) is not None and m.group(1) in stems
            )
            if stale and p.is_file():
                try:
                    p.unlink()
                    logging.getLogger("creaselab").info("removed %s, left by an interrupted run", p.name)
                except OSError:
                    pass

    def _read_manifest(self) -> list[str]:
        try:
            data = json.loads((self.root / MANIFEST).read_text())
            return [str(x) for x in data.get("files", [])]
        except (OSError, ValueError, AttributeError):
            return []

    def path(self, name: str) -> Path | None:
        """Checked destination path of an output file (None without --out)."""
        if self.root is None:
            return None
        if os.sep in name or name.startswith("."):
            raise ValueError(f"output names are plain file names, got {name!r}")
        dest = self.root / name
        if self._key(dest) in self._inputs:
            raise InputError(f"refusing to overwrite the input {dest}; choose another --out")
        if dest.exists() and name not in self._owned:
            raise InputError(
                f"{dest} exists and was not written by creaselab; choose another --out or move it"
            )
        return dest

    def check(self, names: Iterable[str]) -> None:
        """Refuse now (InputError) if any of ``names`` could not be written later: an input or
        a file creaselab did not write.  A command that writes several files calls this
        before its work, so that it does not leave half a report beside the refusal."""
        if self.root is not None:
            for name in names:
                self.path(name)

    def _own(self, name: str) -> None:
        """List ``name`` in the manifest *before* the file is renamed into place: a run
        stopped between the two (SIGTERM right after the rename, as
        tests/robustness/test_faults.py does) must not leave a finished file that the
        resumed run then refuses as not written by creaselab.  A listed name whose file
        never appeared is harmless (ownership is only asked of existing files)."""
        if name in self._owned:
            return
        self._owned.add(name)
        try:
            atomic_write_text(self.root / MANIFEST, json.dumps({"files": sorted(self._owned)}, indent=1))
        except OSError as exc:
            raise CommandError(f"cannot write into {self.root}: {exc.strerror}") from None

    def write_bytes(self, name: str, data: bytes) -> Path | None:
        """Write a file atomically; returns its path (None without --out)."""
        dest = self.path(name)
        if dest is None:
            return None
        self._own(name)
        try:
            atomic_write_bytes(dest, data)
        except OSError as exc:
            raise CommandError(f"cannot write {dest}: {exc.strerror}") from None
        self._written.append(name)
        return dest

    def write_text(self, name: str, text: str) -> Path | None:
        """Write a text file atomically."""
        return self.write_bytes(name, text.encode("utf-8"))

    def write_json(self, name: str, obj) -> Path | None:
        """Write a result object as JSON atomically; a dict gets the ``software`` record
        (:func:`accordion.provenance.software`) where it has none (in the file only: ``obj``
        is left as it was)."""
        if isinstance(obj, dict) and "software" not in obj:
            obj = {**obj, "software": software()}
        return self.write_text(name, dumps(obj) + "\n")

    def write_result(self, name: str, result: dict) -> Path | None:
        """Write a command's JSON result with its ``elapsed_s`` (seconds since the command
        started; kept as the value printed on stdout).  Until 2026-12-13 the files lacked the
        key, which run() added only to stdout."""
        stamp(result, self.started)
        return self.write_json(name, result)

    def write_with(self, name: str, writer: Callable[[Path], None], suffix: str | None = None) -> Path | None:
        """Let ``writer(tmp_path)`` write a file (e.g. matplotlib, open3d), then
        rename it into place atomically."""
        dest = self.path(name)
        if dest is None:
            return None
        suffix = suffix if suffix is not None else dest.suffix
        tmp = dest.with_name(f".{dest.stem}.partial{suffix}")
        try:
            writer(tmp)
            self._own(name)
            os.replace(tmp, dest)
        except BaseException as exc:
            try:
                tmp.unlink()
            except OSError:
                pass
            if isinstance(exc, OSError):
                raise CommandError(f"cannot write {dest}: {exc.strerror or exc}") from None
            raise
        self._written.append(name)
        return dest

    def read_owned(self, name: str) -> bytes | None:
        """The bytes of ``name`` when an earlier run of creaselab wrote it here (listed in the
        manifest), else None (also without --out)."""
        if self.root is None or name not in self._owned:
            return None
        try:
            return (self.root / name).read_bytes()
        except OSError:
            return None

    def remove(self, name: str) -> None:
        """Delete ``name`` if creaselab wrote it here, and drop it from the manifest (a
        command's scratch files once its results are written: simulate-accordion's stage
        checkpoints).  Files creaselab did not write are never touched."""
        if self.root is None or name not in self._owned:
            return
        try:
            (self.root / name).unlink(missing_ok=True)
        except OSError as exc:
            raise CommandError(f"cannot remove {self.root / name}: {exc.strerror}") from None
        self._owned.discard(name)
        try:
            atomic_write_text(self.root / MANIFEST, json.dumps({"files": sorted(self._owned)}, indent=1))
        except OSError as exc:
            raise CommandError(f"cannot write into {self.root}: {exc.strerror}") from None

    def owned(self, prefix: str = "") -> list[str]:
        """Names creaselab wrote here (per the manifest) that start with ``prefix``."""
        return sorted(n for n in getattr(self, "_owned", ()) if n.startswith(prefix))

    def resumable(self, name: str, key: str | None) -> dict | None:
        """The JSON result ``name`` of an earlier run with the same ``key``, if any.

        Batches write each item's result atomically with a ``run_key``; a rerun into the
        same folder reuses the items whose key matches (see :func:`run_key`).
        """
        if self.root is None or key is None:
            return None
        try:
            d = json.loads((self.root / name).read_text())
        except (OSError, ValueError):
            return None
        return d if isinstance(d, dict) and d.get("run_key") == key else None

    @property
    def written(self) -> list[str]:
        """Names written by this run."""
        return list(self._written)


def run_key(path, *parts) -> str | None:
    """Fingerprint of one batch item: SHA-256 of a file's bytes and the repr of
    ``parts`` (its options); None when the file cannot be read."""
    import hashlib

    try:
        h = hashlib.sha256(Path(path).read_bytes())
    except OSError:
        return None
    for part in parts:
        h.update(repr(part).encode())
    return h.hexdigest()


def stamp(result: dict, started: float) -> dict:
    """Add what a command's JSON result carries, where the handler did not set it:
    ``elapsed_s`` (seconds since ``started``, a ``time.perf_counter()`` value) and
    ``software`` (:func:`accordion.provenance.software`: the code and library versions that
    made it).  Every result a command prints or writes has it (:meth:`OutputDir.write_json`);
    the error object of the contract, ``{"error": ..., "exit_code": N}``, stays as it is."""
    result.setdefault("elapsed_s", time.perf_counter() - started)
    result.setdefault("software", software())
    return result


def _setup_logging(debug: bool, quiet: bool) -> None:
    level = logging.DEBUG if debug else (logging.ERROR if quiet else logging.INFO)
    handler = logging.StreamHandler(sys.stderr)
    handler.setFormatter(logging.Formatter("%(message)s"))
    root = logging.getLogger("creaselab")
    root.handlers[:] = [handler]
    root.setLevel(level)
    root.propagate = False


def _summary(result: dict) -> str:
    lines = []
    for k, v in result.items():
        if k == "software" and isinstance(v, dict):
            v = v.get("creaselab")  # the libraries' versions are in the JSON (--json)
        elif isinstance(v, (list, dict)) and len(json.dumps(v, default=str)) > 100:
            v = f"<{type(v).__name__} of {len(v)}>"
        lines.append(f"{k}: {v}")
    return "\n".join(lines)


def run(
    parser: argparse.ArgumentParser,
    handler: Callable[[argparse.Namespace, OutputDir], dict],
    argv: Sequence[str] | None = None,
    inputs: Callable[[argparse.Namespace], Iterable] = lambda a: (),
    resumable: bool | Callable[[argparse.Namespace], bool] = False,
) -> int:
    """Parse arguments, run a command, report per the conventions; return the exit code.

    Parameters
    ----------
    parser : ArgumentParser
        From :func:`make_parser`.
    handler : callable
        ``handler(args, out) -> dict``: the JSON result.  It raises InputError
        (exit 2) or AnalysisError (exit 3).
    argv : list of str, optional
    inputs : callable
        ``inputs(args)`` lists input paths that ``--out`` must never overwrite.
    resumable : bool or callable
        The command resumes a stopped run (batches; ``simulate-accordion --out``): a SIGTERM's
        error line says to rerun it.  A callable decides from the parsed arguments.
    """
    args = None

    def stopped_line() -> str:
        can = resumable(args) if callable(resumable) and args is not None else resumable is True
        return "terminated (SIGTERM)" + ("; rerun the same command to resume" if can else "")

    argv = list(sys.argv[1:] if argv is None else argv)
    want_json = "--json" in argv
    debug = "--debug" in argv
    t0 = time.perf_counter()
    previous = _terminate_as_exception()
    try:
        args = parser.parse_args(argv)
        software()  # read now: the record names the code that was loaded, even if edited later
        _setup_logging(args.debug, args.quiet)
        out = OutputDir(getattr(args, "out", None), inputs(args))
        result = handler(args, out)
        stamp(result, t0)
        text = dumps(result) if want_json else _summary(result)
        sys.stdout.write(text + "\n")
        sys.stdout.flush()
        return EXIT_OK
    except SystemExit as exc:  # --help
        return int(exc.code or 0) if isinstance(exc.code, int) else 0
    except CommandError as exc:
        if debug:
            import traceback

            traceback.print_exc()
        return _fail(str(exc), exc.exit_code, want_json, exc.result)
    except KeyboardInterrupt:
        return _fail("interrupted", 130, want_json)
    except _Terminated:
        return _fail(stopped_line(), 128 + signal.SIGTERM, want_json)
    except MemoryError:
        return _fail("out of memory: try a smaller input or a coarser setting", EXIT_ANALYSIS, want_json)
    except Exception as exc:  # noqa: BLE001 - the contract forbids tracebacks
        signalled = _signal_behind(exc)
        if signalled is KeyboardInterrupt:
            return _fail("interrupted", 130, want_json)
        if signalled is _Terminated:
            return _fail(stopped_line(), 128 + signal.SIGTERM,
                         want_json)
        if debug:
            raise
        return _fail(
            f"internal error ({type(exc).__name__}: {exc}); rerun with --debug and report it",
            EXIT_ANALYSIS,
            want_json,
        )
    finally:
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)


def _signal_behind(exc: BaseException):
    """KeyboardInterrupt or _Terminated when one of them is what ``exc`` wraps: a signal
    that arrives inside a numba kernel surfaces as "SystemError: CPUDispatcher(...)
    returned a result with an exception set", the signal's exception as its context."""
    seen = set()
    e = exc
    while e is not None and id(e) not in seen:
        seen.add(id(e))
        for kind in (KeyboardInterrupt, _Terminated):
            if isinstance(e, kind):
                return kind
        e = e.__cause__ or e.__context__
    return None


class _Terminated(BaseException):
    """Raised in the main thread on SIGTERM so that ``finally`` blocks (temporary
    files, worker pools) run before the process exits."""


_MAIN_PID: list[int] = []


def _raise_terminated(signum, frame):  # noqa: ARG001 - signal handler signature
    if _MAIN_PID and os.getpid() != _MAIN_PID[-1]:
        # a forked worker inherited the handler: die the default way, as before
        signal.signal(signal.SIGTERM, signal.SIG_DFL)
        os.kill(os.getpid(), signal.SIGTERM)
        return
    raise _Terminated()


def _terminate_as_exception():
    """Install the SIGTERM handler (main thread only); returns the previous one."""
    import threading

    if threading.current_thread() is not threading.main_thread():
        return None
    _MAIN_PID[:] = [os.getpid()]
    try:
        return signal.signal(signal.SIGTERM, _raise_terminated)
    except (ValueError, OSError):
        return None


def _fail(message: str, code: int, want_json: bool, result: dict | None = None) -> int:
    message = " ".join(str(message).split())
    sys.stderr.write(f"error: {message}\n")
    sys.stderr.flush()
    if want_json:
        obj = dict(result or {})
        obj.update({"error": message, "exit_code": code})
        sys.stdout.write(dumps(obj, indent=None) + "\n")
        sys.stdout.flush()
    return code
