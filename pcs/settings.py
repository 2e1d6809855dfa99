"""Run settings as a file: ``settings.toml`` written by a run, read back by ``--config``.

A command that supports it (``pcs simulate``) writes every option it ran
with, other than where its output went, into ``settings.toml`` in its
output folder (:func:`settings_text`). ``pcs simulate --config FILE``
reads such a file: each key is an option's long name, and its value is
passed through the same argparse checks as if it were typed on the command
line, before the flags actually typed, so those override the file
(:func:`config_argv`). An unknown key, or a value of the wrong kind, is an
error naming the file and the key.
"""

import tomllib
from pathlib import Path

from pcs.errors import InputFileError

__all__ = ["settings_text", "config_argv", "SKIP"]

#: Options that say where and how a run reports, not what it runs: never written, not accepted.
SKIP = frozenset({"out", "force", "config", "quiet", "help"})


def _options(parser):
    """(key, action) of every long option of ``parser`` that a settings file holds, in parser order."""
    out = []
    for a in parser._actions:  # argparse has no public iterator over a parser's actions
        longs = [s for s in a.option_strings if s.startswith("--")]
        if not longs or a.dest in SKIP:
            continue
        out.append((longs[0][2:], a))
    return out


def _toml_value(v):
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, float)):
        return repr(v)
    return '"' + str(v).replace("\\", "\\\\").replace('"', '\\"') + '"'


def settings_text(parser, args, command):
    """The TOML text of ``args`` for ``parser``'s options (unset options, None, are left out)."""
    lines = [f"# pcs {command}: the settings of this run (every option but where its output went).",
             f"# Repeat it with: pcs {command} --config settings.toml --out NEW_FOLDER", ""]
    for key, a in _options(parser):
        v = getattr(args, a.dest, None)
        if v is None or (a.nargs == 0 and v is False):
            continue
        lines.append(f"{key} = {_toml_value(v)}")
    return "\n".join(lines) + "\n"


def config_argv(parser, path):
    """The command-line arguments a settings file stands for (to be put before the typed ones).

    Raises
    ------
    InputFileError
        Naming the file and the key: unreadable, not TOML (with line and column), an unknown key,
        a table or a list where a value is expected.
    """
    path = Path(path)
    try:
        doc = tomllib.loads(path.read_bytes().decode("utf-8-sig"))
    except OSError as exc:
        raise InputFileError(path, None, f"cannot read the settings file ({exc.strerror})") from None
    except UnicodeDecodeError as exc:
        raise InputFileError(path, None, f"not UTF-8 text (byte {exc.start})") from None
    except tomllib.TOMLDecodeError as exc:
        raise InputFileError(path, None, f"not valid TOML: {exc}") from None
    options = dict(_options(parser))
    argv = []
    for key, v in doc.items():
        a = options.get(key)
        if a is None:
            known = ", ".join(sorted(options))
            raise InputFileError(path, None, f"key {key!r}: not a setting of this command (settings: {known})")
        if isinstance(v, (dict, list)):
            raise InputFileError(path, None, f"key {key!r}: must be a single value, got {type(v).__name__}")
        flag = "--" + key
        if a.nargs == 0:  # a switch
            if not isinstance(v, bool):
                raise InputFileError(path, None, f"key {key!r}: must be true or false, got {v!r}")
            if v:
                argv.append(flag)
            continue
        # --flag=value: a negative number is a value, not an option
        argv.append(f"{flag}={repr(v) if isinstance(v, float) else str(v)}")
    return argv
