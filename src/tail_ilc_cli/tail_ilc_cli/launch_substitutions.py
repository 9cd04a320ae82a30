"""The substitutions of launch files, ``$(name args...)``, as jazzy's launch and
launch_ros perform them (launch_file.py lists them), and the package lookups they and
the launch-file reader share."""
from __future__ import annotations

import math
import os
import shlex
import shutil
import subprocess
import uuid
from pathlib import Path
from typing import Protocol

import yaml


class Scope(Protocol):
    """What a substitution sees of launch_file.Scope: the file and the configurations."""

    file: Path
    variables: dict[str, str]


class LaunchError(ValueError):
    """A launch file this reader cannot take: the file, the entity and why."""


def substitute(text: str, scope: Scope) -> str:
    """Resolve every ``$(name args...)`` in ``text``, innermost first."""
    out, i = [], 0
    while i < len(text):
        start = text.find("$(", i)
        if start < 0:
            out.append(text[i:])
            break
        out.append(text[i:start])
        end = _closing(text, start + 2)
        out.append(_one(substitute(text[start + 2:end], scope), scope))
        i = end + 1
    return "".join(out)


def _closing(text: str, i: int) -> int:
    depth, quote = 1, None
    while i < len(text):
        c = text[i]
        if quote:
            quote = None if c == quote else quote
        elif c in "'\"":
            quote = c
        elif text.startswith("$(", i):
            depth += 1
            i += 1
        elif c == ")":
            depth -= 1
            if depth == 0:
                return i
        i += 1
    raise LaunchError(f"unclosed substitution in {text!r}")


def _one(body: str, scope: Scope) -> str:
    name, *args = shlex.split(body)
    where = f"{scope.file}: $({body})"
    if name in ARITY and not ARITY[name][0] <= len(args) <= ARITY[name][1]:
        low, high = ARITY[name]
        want = str(low) if low == high else f"{low} to {high}" if high < 99 else f"{low}+"
        raise LaunchError(f"{where}: $({name}) takes {want} argument(s), not {len(args)}")
    if name == "var":
        if args[0] not in scope.variables:
            raise LaunchError(f"{scope.file}: $(var {args[0]}): no launch argument or let "
                              f"named {args[0]!r}")
        return scope.variables[args[0]]
    if name == "env":
        if len(args) == 1 and args[0] not in os.environ:
            raise LaunchError(f"{scope.file}: $(env {args[0]}): environment variable not set")
        return os.environ.get(args[0], args[1] if len(args) > 1 else "")
    if name == "optenv":
        raise LaunchError(f"{where}: launch has no $(optenv) (ROS 1's); $(env NAME DEFAULT) "
                          "gives DEFAULT when NAME is not set")
    if name in ("find-pkg-share", "find-pkg-prefix"):
        prefix = package_prefix(args[0])
        return str(Path(prefix, "share", args[0])) if name == "find-pkg-share" else prefix
    if name == "exec-in-pkg":
        return executable(args[1], args[0])
    if name == "find-exec":
        found = shutil.which(args[0])
        if found is None:
            raise LaunchError(f"{where}: executable {args[0]!r} not found on the PATH")
        return found
    if name == "dirname":
        return str(scope.file.parent)
    if name == "filename":
        return str(scope.file)
    if name == "file-content":
        try:
            return Path(args[0]).read_text()
        except OSError as exc:
            raise LaunchError(f"{where}: file not found: {args[0]} ({exc.strerror})") from exc
    if name == "command":
        return _command(args, where)
    if name == "eval":
        names = {**vars(math), "math": math}   # launch's PythonExpression: builtins, math
        try:
            return str(eval(args[0], {}, names))  # noqa: S307 - the user's own launch file
        except Exception as exc:  # noqa: BLE001 - any error of the user's expression
            raise LaunchError(f"{scope.file}: $(eval {args[0]!r}): {exc}") from exc
    if name == "anon":
        return f"{args[0]}_{uuid.uuid4().hex[:12]}"
    if name in ("any", "all"):
        raise LaunchError(f"{where}: jazzy's launch fails on $({name}) in a launch file "
                          "(AnySubstitution/AllSubstitution take no 'args'); nest $(and) "
                          "and $(or)")
    if name in ("not", "and", "or"):
        values = [typed_bool(v, where) for v in args]
        result = {"not": lambda v: not v[0], "and": lambda v: v[0] and v[1],
                  "or": lambda v: v[0] or v[1]}[name](values)
        return str(result).lower()
    if name in ("equals", "not-equals"):
        return str(_equal(*args) == (name == "equals")).lower()
    if name == "if":
        return args[1] if typed_bool(args[0], where) else (args[2] if len(args) > 2 else "")
    raise LaunchError(f"{scope.file}: substitution $({name}) is not supported here")


ARITY = {"var": (1, 1), "env": (1, 2), "find-pkg-share": (1, 1), "find-pkg-prefix": (1, 1),
         "exec-in-pkg": (2, 2), "find-exec": (1, 1), "file-content": (1, 1),
         "command": (1, 2), "eval": (1, 1), "anon": (1, 1), "not": (1, 1), "and": (2, 2),
         "or": (2, 2), "equals": (2, 2),
         "not-equals": (2, 2), "if": (2, 3)}


def typed_bool(value: str, where: str) -> bool:
    """A substitution's boolean as launch types it: 1 and 0, else what YAML reads as one
    (true, False, yes, off ...)."""
    value = {"1": "true", "0": "false"}.get(value, value)
    try:
        out = yaml.safe_load(value)
    except yaml.YAMLError:
        out = None
    if not isinstance(out, bool):
        raise LaunchError(f"{where}: {value!r} is not a boolean")
    return out


def _equal(left: str, right: str) -> bool:
    """launch's equals: as booleans when both are, as floats (isclose) when both are."""
    flags = ("true", "false", "1", "0")
    if left.lower() in flags and right.lower() in flags:
        return (left.lower() in ("true", "1")) == (right.lower() in ("true", "1"))
    try:
        return math.isclose(float(left), float(right))
    except ValueError:
        return left == right


def _command(args: list[str], where: str) -> str:
    """launch's $(command CMD [on_stderr]): CMD's stdout; failing when it fails, and on
    stderr output as on_stderr says (fail, the default; ignore; warn; capture)."""
    on_stderr = args[1] if len(args) > 1 else "fail"
    if on_stderr not in ("fail", "ignore", "warn", "capture"):
        raise LaunchError(f"{where}: on_stderr is one of fail, ignore, warn, capture, not "
                          f"{on_stderr!r}")
    try:
        result = subprocess.run(shlex.split(args[0]), stdout=subprocess.PIPE, text=True,
                                stderr=subprocess.STDOUT if on_stderr == "capture" else
                                subprocess.PIPE, timeout=60, check=False)
    except (OSError, subprocess.TimeoutExpired) as exc:
        raise LaunchError(f"{where}: {exc}") from exc
    if result.returncode != 0:
        told = f": {result.stderr.strip()}" if result.stderr else ""
        raise LaunchError(f"{where}: executed command failed (exit code "
                          f"{result.returncode}){told}")
    if result.stderr and on_stderr == "fail":
        raise LaunchError(f"{where}: executed command showed stderr output: "
                          f"{result.stderr.strip()}")
    if result.stderr and on_stderr == "warn":
        print(f"[WARNING] [launch]: {where}: stderr: {result.stderr.strip()}", flush=True)
    return result.stdout


def package_prefix(package: str) -> str:
    """The install prefix of ``package`` on AMENT_PREFIX_PATH (LaunchError otherwise)."""
    for prefix in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep):
        marker = Path(prefix, "share", "ament_index", "resource_index", "packages", package)
        if prefix and marker.is_file():
            return prefix
    raise LaunchError(f"package {package!r} not found on AMENT_PREFIX_PATH")


def truthy(value: str, what: str) -> bool:
    """launch's condition values: true/false/1/0, any case."""
    if value.strip().lower() in ("true", "1"):
        return True
    if value.strip().lower() in ("false", "0"):
        return False
    raise LaunchError(f"{what}: {value!r} is not a boolean (true, false, 1 or 0)")


def executable(package: str, name: str) -> str:
    """The one executable ``name`` under ``<prefix>/lib/<package>`` (as ros2run finds
    it; LaunchError when there is none or more than one)."""
    found = [Path(d, f) for d, dirs, files in os.walk(Path(package_prefix(package), "lib",
                                                            package))
             for f in files if f == name and os.access(Path(d, f), os.X_OK)]
    if len(found) != 1:
        raise LaunchError(f"executable {name!r} of package {package!r}: "
                          f"{'not found' if not found else 'found more than once'}")
    return str(found[0])
