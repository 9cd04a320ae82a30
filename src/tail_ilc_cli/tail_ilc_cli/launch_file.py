"""ROS 2 launch files (the XML and YAML front ends of launch/launch_ros, jazzy) read into
the processes they start, without the launch package: the entities ``arg``, ``let``,
``node`` (with ``param``, ``remap``, ``env``), ``executable``, ``group`` (``scoped``),
``push-ros-namespace``, ``include``, ``log``; the conditions ``if``/``unless``; the
substitutions ``$(var)``, ``$(env)``, ``$(optenv)``, ``$(find-pkg-share)``,
``$(find-pkg-prefix)``, ``$(dirname)``, ``$(filename)``, ``$(eval)`` and ``$(anon)``.
Anything else is refused by name (LaunchError), so a file read here means the same to
the real ``ros2 launch``."""
from __future__ import annotations

import math
import os
import shlex
import uuid
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path

import yaml


class LaunchError(ValueError):
    """A launch file this reader cannot take: the file, the entity and why."""


@dataclass
class Entity:
    """One launch entity: its tag, attributes (strings, substitutions unresolved) and
    children (a node's params and remaps, a group's entities)."""

    tag: str
    attrs: dict[str, str]
    children: list[Entity] = field(default_factory=list)


@dataclass
class Process:
    """A process to start: its command, a label (``exec-N`` as launch prints it), the
    environment it adds and its working directory."""

    label: str
    cmd: list[str]
    env: dict[str, str] = field(default_factory=dict)
    cwd: str | None = None


@dataclass
class Scope:
    """What substitutions and namespaces see: launch configurations and the namespace
    pushed so far (a scoped group or an include gets a copy)."""

    file: Path
    variables: dict[str, str]
    namespace: str = ""
    declared: dict[str, Entity] = field(default_factory=dict)

    def child(self, file: Path | None = None) -> Scope:
        return Scope(file or self.file, dict(self.variables), self.namespace, self.declared)


ENTITIES = {"arg", "let", "node", "executable", "group", "push-ros-namespace",
            "push_ros_namespace", "include", "log"}
NODE_ATTRS = {"pkg", "exec", "name", "namespace", "output", "args", "ros_args", "if",
              "unless", "launch-prefix", "respawn", "respawn_delay", "emulate_tty"}


# ---- reading files -----------------------------------------------------------------
def read(path: Path) -> list[Entity]:
    """The top-level entities of an XML (``.xml``) or YAML (``.yaml``/``.yml``) file."""
    text = path.read_text()
    if path.suffix == ".xml":
        try:
            root = ET.fromstring(text)
        except ET.ParseError as exc:
            raise LaunchError(f"{path}: not XML: {exc}") from exc
        if root.tag != "launch":
            raise LaunchError(f"{path}: the root element is <{root.tag}>, not <launch>")
        return [_from_xml(e) for e in root]
    if path.suffix in (".yaml", ".yml"):
        try:
            doc = yaml.safe_load(text)
        except yaml.YAMLError as exc:
            raise LaunchError(f"{path}: not YAML: {exc}") from exc
        if not isinstance(doc, dict) or not isinstance(doc.get("launch"), list):
            raise LaunchError(f"{path}: a YAML launch file is a mapping with a 'launch' list")
        return [_from_yaml(e, path) for e in doc["launch"]]
    raise LaunchError(f"{path}: launch files here are .xml or .yaml (a Python launch file "
                      "needs the launch package of a full ROS 2 install)")


def _from_xml(element) -> Entity:
    return Entity(element.tag, dict(element.attrib), [_from_xml(e) for e in element])


def _from_yaml(item, path: Path) -> Entity:
    if not isinstance(item, dict) or len(item) != 1:
        raise LaunchError(f"{path}: each launch entry is a mapping with one key (the "
                          f"entity), not {item!r}")
    (tag, body), = item.items()
    return _yaml_entity(tag, body or {}, path)


def _yaml_entity(tag: str, body, path: Path) -> Entity:
    if not isinstance(body, dict):
        raise LaunchError(f"{path}: '{tag}' must be a mapping, not {body!r}")
    attrs, children = {}, []
    for key, value in body.items():
        if key == "children":
            children += [_from_yaml(e, path) for e in value or []]
        elif isinstance(value, list):  # a node's param/remap/env, an include's arg
            children += [_yaml_entity(key, v, path) for v in value]
        else:
            attrs[key] = _yaml_str(value)
    return Entity(tag, attrs, children)


def _yaml_str(value) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    return str(value)


# ---- substitutions -----------------------------------------------------------------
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
    if name == "var":
        if args[0] not in scope.variables:
            raise LaunchError(f"{scope.file}: $(var {args[0]}): no launch argument or let "
                              f"named {args[0]!r}")
        return scope.variables[args[0]]
    if name in ("env", "optenv"):
        if name == "env" and len(args) == 1 and args[0] not in os.environ:
            raise LaunchError(f"{scope.file}: $(env {args[0]}): environment variable not set")
        return os.environ.get(args[0], args[1] if len(args) > 1 else "")
    if name in ("find-pkg-share", "find-pkg-prefix"):
        prefix = package_prefix(args[0])
        return str(Path(prefix, "share", args[0])) if name == "find-pkg-share" else prefix
    if name == "dirname":
        return str(scope.file.parent)
    if name == "filename":
        return str(scope.file)
    if name == "eval":
        try:  # launch's PythonExpression: the expression with the math module's names
            return str(eval(args[0], {"__builtins__": {}}, vars(math)))  # noqa: S307
        except Exception as exc:  # noqa: BLE001 - any error of the user's expression
            raise LaunchError(f"{scope.file}: $(eval {args[0]!r}): {exc}") from exc
    if name == "anon":
        return f"{args[0]}_{uuid.uuid4().hex[:12]}"
    raise LaunchError(f"{scope.file}: substitution $({name}) is not supported here")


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


# ---- evaluation --------------------------------------------------------------------
@dataclass
class Launch:
    """Reads a launch file into processes (``processes``) and messages (``logs``)."""

    processes: list[Process] = field(default_factory=list)
    logs: list[str] = field(default_factory=list)
    _counts: dict[str, int] = field(default_factory=dict)

    def load(self, path: Path, arguments: dict[str, str], scope: Scope | None = None) -> None:
        """Evaluate ``path`` with launch arguments ``arguments`` (name -> value)."""
        scope = Scope(path, {}) if scope is None else scope.child(path)
        scope.declared = {}
        entities = read(path)
        for e in entities:  # arguments are known before anything uses them
            if e.tag == "arg":
                self._arg(e, arguments, scope)
        for e in entities:
            if e.tag != "arg":
                self.entity(e, scope)

    def _arg(self, e: Entity, arguments: dict[str, str], scope: Scope) -> None:
        name = e.attrs.get("name")
        if not name:
            raise LaunchError(f"{scope.file}: <arg> without a name")
        scope.declared[name] = e
        if name in arguments:
            scope.variables[name] = arguments[name]
        elif "default" in e.attrs:
            scope.variables[name] = substitute(e.attrs["default"], scope)
        else:
            raise LaunchError(f"{scope.file}: launch argument {name!r} is required (no "
                              f"default): pass {name}:=VALUE")

    def entity(self, e: Entity, scope: Scope) -> None:
        """Evaluate one entity (a LaunchError always names the file it is in)."""
        try:
            self._entity(e, scope)
        except LaunchError as exc:
            if str(scope.file) in str(exc):
                raise
            raise LaunchError(f"{scope.file}: {exc}") from exc

    def _entity(self, e: Entity, scope: Scope) -> None:
        if e.tag not in ENTITIES:
            raise LaunchError(f"{scope.file}: <{e.tag}> is not supported here (supported: "
                              f"{', '.join(sorted(ENTITIES))})")
        if not self._condition(e, scope):
            return
        if e.tag == "let":
            scope.variables[e.attrs["name"]] = substitute(e.attrs.get("value", ""), scope)
        elif e.tag == "arg":
            self._arg(e, {}, scope)
        elif e.tag in ("push-ros-namespace", "push_ros_namespace"):
            scope.namespace = join_namespace(scope.namespace,
                                             substitute(e.attrs.get("namespace", ""), scope))
        elif e.tag == "group":
            inner = scope.child() if truthy(e.attrs.get("scoped", "true"), "scoped") \
                else scope
            for child in e.children:
                self.entity(child, inner)
        elif e.tag == "include":
            args = {substitute(a.attrs["name"], scope): substitute(a.attrs.get("value", ""),
                                                                   scope)
                    for a in e.children if a.tag == "arg"}
            file = Path(substitute(e.attrs["file"], scope))
            self.load(file, args, scope)
        elif e.tag == "log":
            self.logs.append(substitute(e.attrs.get("message", ""), scope))
        elif e.tag == "node":
            self.processes.append(self._node(e, scope))
        else:
            self.processes.append(self._executable(e, scope))

    def _condition(self, e: Entity, scope: Scope) -> bool:
        if "if" in e.attrs and not truthy(substitute(e.attrs["if"], scope), f"<{e.tag} if>"):
            return False
        return not ("unless" in e.attrs and truthy(substitute(e.attrs["unless"], scope),
                                                   f"<{e.tag} unless>"))

    def _label(self, name: str) -> str:
        self._counts[name] = self._counts.get(name, 0) + 1
        return f"{name}-{self._counts[name]}"

    def _node(self, e: Entity, scope: Scope) -> Process:
        unknown = set(e.attrs) - NODE_ATTRS
        if unknown:
            raise LaunchError(f"{scope.file}: <node> attribute(s) {', '.join(sorted(unknown))}"
                              " not supported here")
        a = {k: substitute(v, scope) for k, v in e.attrs.items()}
        if not a.get("pkg") or not a.get("exec"):
            raise LaunchError(f"{scope.file}: <node> needs pkg and exec")
        cmd = [*shlex.split(a.get("launch-prefix", "")), executable(a["pkg"], a["exec"]),
               *shlex.split(a.get("args", "")), "--ros-args"]
        if a.get("name"):
            cmd += ["-r", f"__node:={a['name']}"]
        namespace = join_namespace(scope.namespace, a.get("namespace", ""))
        if namespace:
            cmd += ["-r", f"__ns:={namespace}"]
        env = {}
        for child in e.children:
            c = {k: substitute(v, scope) for k, v in child.attrs.items()}
            if child.tag == "param" and "from" in c:
                cmd += ["--params-file", c["from"]]
            elif child.tag == "param" and "name" in c and "value" in c:
                # an empty value is the empty string, as launch_ros reads it
                cmd += ["-p", f"{c['name']}:={c['value'] or chr(39) * 2}"]
            elif child.tag == "remap" and "from" in c and "to" in c:
                cmd += ["-r", f"{c['from']}:={c['to']}"]
            elif child.tag == "env" and "name" in c:
                env[c["name"]] = c.get("value", "")
            else:
                raise LaunchError(f"{scope.file}: <node> child <{child.tag} "
                                  f"{' '.join(sorted(c))}> is not supported here (param "
                                  "name/value or from, remap from/to, env name/value)")
        cmd += shlex.split(a.get("ros_args", ""))
        return Process(self._label(a["exec"]), cmd, env)

    def _executable(self, e: Entity, scope: Scope) -> Process:
        a = {k: substitute(v, scope) for k, v in e.attrs.items()}
        if not a.get("cmd"):
            raise LaunchError(f"{scope.file}: <executable> needs cmd")
        cmd = [*shlex.split(a.get("launch-prefix", "")), *shlex.split(a["cmd"]),
               *shlex.split(a.get("args", ""))]
        env = {substitute(c.attrs["name"], scope): substitute(c.attrs.get("value", ""), scope)
               for c in e.children if c.tag == "env"}
        return Process(self._label(a.get("name") or Path(cmd[0]).name), cmd, env,
                       a.get("cwd"))


def join_namespace(outer: str, inner: str) -> str:
    """launch_ros's namespace rule: an absolute inner namespace replaces the outer one."""
    if inner.startswith("/"):
        return inner.rstrip("/") or ""
    parts = [p for p in (outer.strip("/"), inner.strip("/")) if p]
    return "/" + "/".join(parts) if parts else ""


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


def find_launch_file(package: str, name: str) -> Path:
    """``name`` anywhere under the package's share directory (as ros2launch finds it)."""
    share = Path(package_prefix(package), "share", package)
    found = sorted(p for p in share.rglob(name) if p.is_file())
    if len(found) != 1:
        how = "not found" if not found else "found more than once"
        raise LaunchError(f"file {name!r} was {how} in the share directory of package "
                          f"{package!r} [{share}]")
    return found[0]


def declared_arguments(path: Path) -> list[Entity]:
    """The ``arg`` entities of a file's top level (``ros2 launch -s``)."""
    return [e for e in read(path) if e.tag == "arg"]
