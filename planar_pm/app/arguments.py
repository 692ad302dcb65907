"""The command line's argument types: every option is checked when it is parsed.

``planar-pm``'s parser (:func:`planar_pm.app.cli.build_parser`) types every
option with one of these: a :class:`Number` within both bounds (shown in
``--help``), an input text or binary file, an input folder, an output folder
or file, a robot kind or URDF. A bad value is refused before anything runs,
in one line on stderr with exit status 2 (:class:`Parser`).
"""

from __future__ import annotations

import abc
import argparse
import math
import os
import re
from pathlib import Path
from typing import Any, NoReturn

from planar_pm.robots import KINDS

#: The installed package: no output goes into it.
PACKAGE = Path(__file__).resolve().parents[1]
#: The largest text input read (a config, a study, a URDF, a loop file) [bytes].
MAX_TEXT_BYTES = 64 * 2**20


def _show(x: float) -> str:
    """A bound as written in ``--help``: ``1000``, ``0.01``."""
    return str(int(x)) if float(x).is_integer() and abs(x) < 1e15 else f"{x:g}"


class Number:
    """An argparse ``type=``: a finite number (or integer) within both bounds.

    NaN, infinities, ``''`` and non-numbers are refused; so is an integer
    option given ``2.5``. The message says what is expected::

        argument --duration: expected a number in (0, 1000], got 'nan'

    Args:
        lo: The lower bound.
        hi: The upper bound.
        integer: Integers only (``'4'``, ``'4.0'`` and ``'1e3'`` are taken).
        lo_open: ``lo`` itself is refused.
        hi_open: ``hi`` itself is refused.
        lo_text: How ``lo`` is written in messages (default: its digits).
        hi_text: How ``hi`` is written in messages.
    """

    def __init__(
        self,
        lo: float,
        hi: float,
        *,
        integer: bool = False,
        lo_open: bool = False,
        hi_open: bool = False,
        lo_text: str | None = None,
        hi_text: str | None = None,
    ) -> None:
        if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
            raise ValueError(f"Number: expected finite lo < hi, got {lo!r}, {hi!r}")
        self.lo, self.hi = lo, hi
        self.integer, self.lo_open, self.hi_open = integer, lo_open, hi_open
        self.interval = (
            ("(" if lo_open else "[")
            + (lo_text or _show(lo))
            + ", "
            + (hi_text or _show(hi))
            + (")" if hi_open else "]")
        )
        #: What argparse names in its messages and ``%(type)s``.
        self.__name__ = f"{'an integer' if integer else 'a number'} in {self.interval}"

    def __repr__(self) -> str:
        return self.__name__

    def contains(self, value: float) -> bool:
        """Whether ``value`` lies within the bounds."""
        above = value > self.lo if self.lo_open else value >= self.lo
        below = value < self.hi if self.hi_open else value <= self.hi
        return above and below

    def __call__(self, text: str) -> int | float:
        """The number in ``text``; :class:`argparse.ArgumentTypeError` if it is not one in range."""
        expected = f"expected {self.__name__}, got {text!r}"
        try:
            value = float(text)
        except (TypeError, ValueError, OverflowError):
            raise argparse.ArgumentTypeError(expected) from None
        if not math.isfinite(value):
            raise argparse.ArgumentTypeError(expected)
        if self.integer:
            if not value.is_integer():
                raise argparse.ArgumentTypeError(expected)
            value = int(value)
        if not self.contains(value):
            raise argparse.ArgumentTypeError(expected)
        return value


def _refuse(text: str, reason: str) -> argparse.ArgumentTypeError:
    return argparse.ArgumentTypeError(f"{text!r} {reason}")


class _PathType(abc.ABC):
    """An argparse ``type=`` for a path: ``_check`` raises what is wrong with it.

    An :class:`OSError` while checking (a folder above that may not be
    searched) is refused with its reason too, never a traceback.
    """

    __name__ = "a path"

    def __repr__(self) -> str:
        return self.__name__

    def __call__(self, text: str) -> str:
        """``text``, checked; :class:`argparse.ArgumentTypeError` otherwise."""
        if not text:
            raise argparse.ArgumentTypeError(f"expected {self.__name__}, got ''")
        try:
            return self._check(text)
        except PermissionError:  # stat() needs the right to search every folder above
            raise _refuse(
                text, "cannot be reached: permission denied on a folder above it"
            ) from None
        except OSError as exc:
            raise _refuse(text, f"cannot be checked: {exc.strerror or exc}") from None

    @abc.abstractmethod
    def _check(self, text: str) -> str:
        """``text`` if it is a path of this kind; :class:`argparse.ArgumentTypeError` otherwise."""


def _dangling(path: Path) -> bool:
    return path.is_symlink() and not path.exists()


def _readable_file(text: str, noun: str, suffixes: tuple[str, ...], missing: str) -> Path:
    """An existing regular file of one of ``suffixes`` that this process may read."""
    path = Path(text)
    if _dangling(path):
        raise _refuse(text, f"is a dangling symbolic link (to {os.readlink(path)!r})")
    if not path.exists():
        raise argparse.ArgumentTypeError(f"{missing}: {text!r}")
    if path.is_dir():
        raise _refuse(text, f"is a folder, not a {noun}")
    if not path.is_file():
        raise _refuse(text, f"is not a regular file (a {noun} is expected)")
    if suffixes and path.suffix.lower() not in suffixes:
        raise _refuse(text, f"is not a {' or '.join(suffixes)} file (a {noun} is expected)")
    if not os.access(path, os.R_OK):
        raise _refuse(text, "cannot be read: permission denied")
    if path.stat().st_size == 0:
        raise _refuse(text, f"is empty (a {noun} is expected)")
    return path


class InputTextFile(_PathType):
    """An argparse ``type=``: a readable, non-empty UTF-8 text file (a config, a URDF, ...).

    Refused, each with its own message: ``''``, a missing path, a dangling
    symbolic link, a folder, a device or pipe, another suffix than
    ``suffixes``, a file this process may not read, an empty or blank file,
    a binary file (a NUL byte), text that is not UTF-8, a file over
    :data:`MAX_TEXT_BYTES`. What the text says (TOML, XML, YAML) is read
    later, by the library, whose errors name the key or line.

    Args:
        noun: What the file is, for the messages (``"config file"``).
        suffixes: The suffixes allowed, lower case with the dot (none: any).
        missing: The message for a path that does not exist (the library's
            own words for that file, e.g. ``"no such study file"``).
    """

    def __init__(
        self, noun: str = "file", suffixes: tuple[str, ...] = (), missing: str = "no such file"
    ) -> None:
        self.noun = noun
        self.suffixes = tuple(suffixes)
        self.missing = missing
        kinds = f"{' or '.join(self.suffixes)}, " if self.suffixes else ""
        self.__name__ = f"a {noun} ({kinds}UTF-8 text)"

    def _check(self, text: str) -> str:
        path = _readable_file(text, self.noun, self.suffixes, self.missing)
        if path.stat().st_size > MAX_TEXT_BYTES:
            raise _refuse(text, f"is over {MAX_TEXT_BYTES // 2**20} MB: not a {self.noun}")
        data = path.read_bytes()
        if b"\x00" in data:
            raise _refuse(text, f"is binary (it holds NUL bytes), not a {self.noun}")
        try:
            content = data.decode("utf-8")
        except UnicodeDecodeError as exc:
            raise _refuse(
                text,
                f"is not UTF-8 text (byte 0x{data[exc.start]:02x} at offset {exc.start}); "
                f"a {self.noun} is UTF-8",
            ) from None
        if not content.strip():
            raise _refuse(text, f"is blank (a {self.noun} is expected)")
        return text


class InputBinaryFile(_PathType):
    """An argparse ``type=``: a readable, non-empty regular file (a result ``.npz``).

    Refused: ``''``, a missing path, a dangling link, a folder, a device or
    pipe, a file this process may not read, an empty file. Its content is
    read later, by the library (:meth:`planar_pm.SimResult.load` raises
    :class:`planar_pm.ResultFileError` for a file that is not a result).

    Args:
        noun: What the file is, for the messages.
    """

    def __init__(self, noun: str = "file") -> None:
        self.noun = noun
        self.__name__ = f"a {noun}"

    def _check(self, text: str) -> str:
        _readable_file(text, self.noun, (), "no such file")
        return text


class InputFolder(_PathType):
    """An argparse ``type=``: an existing folder this process may list, holding ``marker``.

    Refused: ``''``, a missing path, a dangling link, a file, a folder that
    may not be read, a folder without ``marker`` (or whose ``marker`` may
    not be read).

    Args:
        noun: What the folder is, for the messages (``"study folder"``).
        marker: A file the folder must hold (``"study.json"``), or ``None``.
    """

    def __init__(self, noun: str = "folder", marker: str | None = None) -> None:
        self.noun = noun
        self.marker = marker
        self.__name__ = f"a {noun}" + (f" (with {marker})" if marker else "")

    def _check(self, text: str) -> str:
        path = Path(text)
        if _dangling(path):
            raise _refuse(text, f"is not a {self.noun}: a dangling symbolic link")
        if not path.exists():
            raise _refuse(text, f"is not a {self.noun}: no such folder")
        if not path.is_dir():
            raise _refuse(text, f"is not a {self.noun}: it is a file")
        if not os.access(path, os.R_OK | os.X_OK):
            raise _refuse(text, f"is a {self.noun} that cannot be read: permission denied")
        if self.marker is not None:
            marker = path / self.marker
            if not marker.is_file():
                raise _refuse(text, f"is not a {self.noun} (no {self.marker} in it)")
            if not os.access(marker, os.R_OK):
                raise _refuse(
                    text, f"is a {self.noun} whose {self.marker} cannot be read: permission denied"
                )
        return text


def _outside_package(text: str) -> None:
    try:
        Path(text).resolve().relative_to(PACKAGE)
    except ValueError:
        return
    raise _refuse(text, f"is inside the installed package {PACKAGE}: write elsewhere")


def _writable_folder(text: str, path: Path) -> None:
    """The existing folder ``path`` (``text``) may be listed and written."""
    if not os.access(path, os.R_OK | os.W_OK | os.X_OK):
        raise _refuse(text, "is a folder that cannot be written: permission denied")


def _creatable(text: str, path: Path) -> None:
    """The missing ``path`` (``text``) can be made: its nearest existing parent is writable."""
    ancestor = path.absolute().parent
    while not ancestor.exists():
        if ancestor.is_symlink():
            raise _refuse(text, f"cannot be created: {str(ancestor)!r} is a dangling link")
        ancestor = ancestor.parent
    if not ancestor.is_dir():
        raise _refuse(text, f"cannot be created: {str(ancestor)!r} is a file, not a folder")
    if not os.access(ancestor, os.W_OK | os.X_OK):
        raise _refuse(text, f"cannot be created in {str(ancestor)!r}: permission denied")


class OutputFolder(_PathType):
    """An argparse ``type=``: a folder to write into (made if absent).

    Refused: ``''``, a path inside the installed package, a dangling link,
    an existing file, a folder this process may not write, a path whose
    nearest existing parent is a file or may not be written.
    """

    __name__ = "an output folder"

    def _check(self, text: str) -> str:
        _outside_package(text)
        path = Path(text)
        if _dangling(path):
            raise _refuse(text, f"is a dangling symbolic link (to {os.readlink(path)!r})")
        if not path.exists():
            _creatable(text, path)
        elif not path.is_dir():
            raise _refuse(text, "is an existing file, not a folder (an output folder is expected)")
        else:
            _writable_folder(text, path)
        return text


class OutputFile(_PathType):
    """An argparse ``type=``: a file to write (replaced if it exists; its folder made if absent).

    Refused: ``''``, a path inside the installed package, a dangling link,
    a folder (unless ``folder_too``), a device or pipe, a path whose folder
    cannot be made or written.

    Args:
        noun: What the file is, for the messages.
        folder_too: An existing folder is taken too (``urdf --out`` with
            ``--robot all``); the command decides.
    """

    def __init__(self, noun: str = "output file", folder_too: bool = False) -> None:
        self.noun = noun
        self.folder_too = folder_too
        self.__name__ = f"an {noun}" + (" or folder" if folder_too else "")

    def _check(self, text: str) -> str:
        _outside_package(text)
        path = Path(text)
        if _dangling(path):
            raise _refuse(text, f"is a dangling symbolic link (to {os.readlink(path)!r})")
        if path.is_dir():
            if not self.folder_too:
                raise _refuse(text, f"is a folder; give a file name (an {self.noun})")
            _writable_folder(text, path)
        elif path.exists() and not path.is_file():
            raise _refuse(text, f"is not a regular file (an {self.noun} is expected)")
        else:  # written beside, then renamed onto it: its folder must take a new file
            _creatable(text, path)
        return text


class RobotArgument(_PathType):
    """An argparse ``type=``: a robot kind (:data:`planar_pm.robots.KINDS`) or a URDF file.

    A kind is taken as it is; anything else must be a ``.urdf`` file that
    :class:`InputTextFile` takes. A name that is neither a kind nor an
    existing file is refused with the list of the kinds.
    """

    def __init__(self) -> None:
        self.urdf = InputTextFile("URDF file", (".urdf",))
        self.__name__ = f"a robot kind ({', '.join(KINDS)}) or a .urdf file"

    def _check(self, text: str) -> str:
        if text in KINDS:
            return text
        if Path(text).suffix.lower() == ".urdf":
            return self.urdf._check(text)
        available = f"unknown robot kind. Available: {', '.join(KINDS)}, or a .urdf file"
        if os.path.lexists(text):
            raise _refuse(text, f"is not a .urdf file: {available}")
        raise _refuse(text, f"is neither a robot kind nor an existing file: {available}")


# The bounds of the numeric options (``--help`` shows them): what a run can hold in
# memory and finish, not only what the library takes.
#: Run length [s]: a run records about 1 kB per controller period (1 ms by default).
DURATION = Number(0.0, 1000.0, lo_open=True)
#: Replay speed: an HTML replay holds 20 frames per second of playback.
SPEED = Number(0.01, 100.0)
SAMPLES_INFO = Number(2, 100_000, integer=True)
SAMPLES_PATH = Number(2, 1_000_000, integer=True)
WORKERS = Number(1, 256, integer=True)
#: Payload mass [kg].
PAYLOAD = Number(0.0, 100.0)
#: An orientation [rad].
PHI = Number(-2 * math.pi, 2 * math.pi, lo_text="-2 pi", hi_text="2 pi")
N_PHI = Number(1, 360, integer=True)
#: Grid points per axis of the maps (memory grows as its square).
RESOLUTION = Number(8, 1000, integer=True)
#: MuJoCo's time step [s] (``planar-pm mjcf``).
TIMESTEP = Number(0.0, 0.1, lo_open=True)

CONFIG_FILE = InputTextFile("config file")
STUDY_FILE = InputTextFile("study file", missing="no such study file")
LOOP_FILE = InputTextFile("loop file", (".yaml", ".yml"))
URDF_FILE = InputTextFile("URDF file", (".urdf",))
RESULT_FILE = InputBinaryFile("result file")
STUDY_FOLDER = InputFolder("study folder", "study.json")
OUT_FOLDER = OutputFolder()
HTML_FILE = OutputFile("output file")
URDF_OUT = OutputFile("output .urdf file", folder_too=True)
MJCF_OUT = OutputFile("output MJCF file")
ROBOT = RobotArgument()
#: Every path type, for the tests that walk the parser.
PATH_TYPES = (InputTextFile, InputBinaryFile, InputFolder, OutputFolder, OutputFile, RobotArgument)


class Parser(argparse.ArgumentParser):
    """An argument parser whose errors are one line: ``planar-pm: error: ...``, status 2.

    The line names the argument and ends with the command's ``--help``; no
    usage block (subcommands' parsers are of this class too).
    """

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        # argparse takes "-1e-3" or "-inf" for an option (its matcher knows
        # "-1" and "-.5" only): read every negative number as a value, so that
        # the range check, not "expected one argument", answers.
        self._negative_number_matcher = re.compile(
            r"^-(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?$|^-(?:inf|infinity|nan)$", re.I
        )

    def error(self, message: str) -> NoReturn:
        """Print one line on stderr and exit with status 2."""
        line = " ".join(str(message).split())
        self.exit(2, f"planar-pm: error: {line} ({self.prog} --help)\n")
