"""ROS 2 launch files (the XML and YAML front ends of launch/launch_ros, jazzy) read into
the processes they start, without the launch package: the entities ``arg``, ``let``,
``node`` (with ``param``, nested ``param``, ``remap``, ``env``; ``exec_name``,
``respawn``), ``executable``, ``group`` (``scoped``), ``push-ros-namespace``,
``include``, ``log``, ``timer``, ``set_env``, ``unset_env``, ``set_parameter``,
``set_remap``; the conditions ``if``/``unless``; the substitutions ``$(var)``,
``$(env)``, ``$(find-pkg-share)``, ``$(find-pkg-prefix)``, ``$(exec-in-pkg)``,
``$(find-exec)``, ``$(dirname)``, ``$(filename)``, ``$(file-content)``, ``$(command)``,
``$(eval)`` (Python with its builtins and math), ``$(anon)``, ``$(not)``, ``$(and)``,
``$(or)``, ``$(equals)``, ``$(not-equals)`` and ``$(if)``. Processes are labelled
``name-N`` with one count over the whole launch in the order they start, as launch's.
Anything else is refused by name (LaunchError), so a file read here means the same to
the real ``ros2 launch``."""
from __future__ import annotations

import shlex
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path

import yaml

from tail_ilc_cli.launch_substitutions import (
    LaunchError,
    executable,
    package_prefix,
    substitute,
    truthy,
    typed_bool,
)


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
    env: dict[str, str | None] = field(default_factory=dict)   # None: unset
    cwd: str | None = None
    delay: float = 0.0               # [s] after launch (the timers around it)
    output: str = "log"              # launch's: screen, log (stderr shown) or both
    respawn: bool = False            # started again when it exits, ...
    respawn_delay: float = 0.0       # [s] ... this long after
    respawn_max_retries: int = -1    # ... this many times (negative: always)

    def environment(self, base: dict[str, str]) -> dict[str, str]:
        """``base`` with this process' variables set and unset."""
        out = dict(base)
        for name, value in self.env.items():
            if value is None:
                out.pop(name, None)
            else:
                out[name] = value
        return out


@dataclass
class Scope:
    """What substitutions and namespaces see: launch configurations and the namespace
    pushed so far (a scoped group or an include gets a copy)."""

    file: Path
    variables: dict[str, str]
    namespace: str = ""
    declared: dict[str, Entity] = field(default_factory=dict)
    env: dict[str, str | None] = field(default_factory=dict)       # set_env / unset_env
    params: list[tuple[str, str]] = field(default_factory=list)    # set_parameter
    remaps: list[tuple[str, str]] = field(default_factory=list)    # set_remap
    delay: float = 0.0                                              # [s] timers around

    def child(self, file: Path | None = None) -> Scope:
        return Scope(file or self.file, dict(self.variables), self.namespace, self.declared,
                     dict(self.env), list(self.params), list(self.remaps), self.delay)


ENTITIES = {"arg", "let", "node", "executable", "group", "push-ros-namespace",
            "push_ros_namespace", "include", "log", "timer", "set_env", "unset_env",
            "set_parameter", "set_remap"}
REFUSED = {  # entities launch has whose meaning here would differ: why, and what to use
    "set_use_sim_time": "jazzy's set_use_sim_time sets use_sim_time on launch's own node, "
                        "not on the nodes it starts; <set_parameter name=\"use_sim_time\" "
                        "value=\"true\"/> sets it on every node after it"}
RESPAWN_ATTRS = {"respawn", "respawn_delay", "respawn_max_retries"}
NODE_ATTRS = {"pkg", "exec", "name", "namespace", "output", "args", "ros_args", "if",
              "unless", "launch-prefix", "emulate_tty", "exec_name", *RESPAWN_ATTRS}
EXECUTABLE_ATTRS = {"cmd", "cwd", "name", "args", "launch-prefix", "output", "if",
                    "unless", "emulate_tty", *RESPAWN_ATTRS}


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


# ---- evaluation --------------------------------------------------------------------
@dataclass
class Launch:
    """Reads a launch file into processes (``processes``) and messages (``logs``)."""

    processes: list[Process] = field(default_factory=list)
    logs: list[str] = field(default_factory=list)
    later_logs: list[tuple[float, str]] = field(default_factory=list)  # [s] in timers

    def load(self, path: Path, arguments: dict[str, str], scope: Scope | None = None) -> None:
        """Evaluate ``path`` with launch arguments ``arguments`` (name -> value)."""
        top = scope is None
        self._evaluate(path, arguments, scope)
        if top:   # launch counts processes as they start: the timers' last, by time
            order = sorted(range(len(self.processes)), key=lambda i: self.processes[i].delay)
            for count, i in enumerate(order, start=1):
                p = self.processes[i]
                p.label = f"{p.label}-{count}"

    def _evaluate(self, path: Path, arguments: dict[str, str], scope: Scope | None) -> None:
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
        if e.tag in REFUSED:
            raise LaunchError(f"{scope.file}: <{e.tag}> is refused here: {REFUSED[e.tag]}")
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
            self._evaluate(file, args, scope)
        elif e.tag == "log":
            message = substitute(e.attrs.get("message", ""), scope)
            if scope.delay:
                self.later_logs.append((scope.delay, message))
            else:
                self.logs.append(message)
        elif e.tag == "timer":   # its entities when it fires (TimerAction: not scoped)
            period = _number(substitute(_required(e, "period", scope), scope), float,
                             "<timer period>", scope)
            outer, scope.delay = scope.delay, scope.delay + max(period, 0.0)
            try:
                for child in e.children:
                    self.entity(child, scope)
            finally:
                scope.delay = outer
        elif e.tag == "set_env":
            scope.env[substitute(_required(e, "name", scope), scope)] = substitute(
                _required(e, "value", scope), scope)
        elif e.tag == "unset_env":
            scope.env[substitute(_required(e, "name", scope), scope)] = None
        elif e.tag == "set_parameter":
            scope.params.append((substitute(_required(e, "name", scope), scope),
                                 substitute(_required(e, "value", scope), scope)))
        elif e.tag == "set_remap":
            scope.remaps.append((substitute(_required(e, "from", scope), scope),
                                 substitute(_required(e, "to", scope), scope)))
        elif e.tag == "node":
            self.processes.append(self._node(e, scope))
        else:
            self.processes.append(self._executable(e, scope))

    def _condition(self, e: Entity, scope: Scope) -> bool:
        if "if" in e.attrs and not truthy(substitute(e.attrs["if"], scope), f"<{e.tag} if>"):
            return False
        return not ("unless" in e.attrs and truthy(substitute(e.attrs["unless"], scope),
                                                   f"<{e.tag} unless>"))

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
        for name, value in scope.params:   # set_parameter's first: the node's own win
            cmd += ["-p", f"{name}:={value or chr(39) * 2}"]
        env, remaps = dict(scope.env), list(scope.remaps)
        for child in e.children:
            c = {k: substitute(v, scope) for k, v in child.attrs.items()}
            if child.tag == "param" and ("from" in c or "value" in c or child.children):
                cmd += self._param(child, scope, "")
            elif child.tag == "remap" and "from" in c and "to" in c:
                remaps.append((c["from"], c["to"]))
            elif child.tag == "env" and "name" in c:
                env[c["name"]] = c.get("value", "")
            else:
                raise LaunchError(f"{scope.file}: <node> child <{child.tag} "
                                  f"{' '.join(sorted(c))}> is not supported here (param "
                                  "name/value or from or nested params, remap from/to, env "
                                  "name/value)")
        cmd += [a for src, dst in remaps for a in ("-r", f"{src}:={dst}")]
        cmd += shlex.split(a.get("ros_args", ""))
        return Process(a.get("exec_name") or Path(cmd[0]).name, cmd, env,
                       delay=scope.delay, **_respawn(a, scope))

    def _param(self, e: Entity, scope: Scope, prefix: str) -> list[str]:
        """A node's <param>: a file, a value, or a group of params under its name (the
        names joined with '.', as launch_ros nests them)."""
        c = {k: substitute(v, scope) for k, v in e.attrs.items()}
        if "from" in c:
            return ["--params-file", c["from"]]
        if not c.get("name"):
            raise LaunchError(f"{scope.file}: <param> needs a name (or from)")
        name = f"{prefix}{c['name']}"
        if e.children:
            if "value" in c:
                raise LaunchError(f"{scope.file}: <param name={name!r}> has both a value "
                                  "and nested params")
            return [a for child in e.children for a in self._param(child, scope, f"{name}.")]
        # an empty value is the empty string, as launch_ros reads it
        return ["-p", f"{name}:={c['value'] or chr(39) * 2}"]

    def _executable(self, e: Entity, scope: Scope) -> Process:
        unknown = set(e.attrs) - EXECUTABLE_ATTRS
        if unknown:
            raise LaunchError(f"{scope.file}: <executable> attribute(s) "
                              f"{', '.join(sorted(unknown))} not supported here")
        a = {k: substitute(v, scope) for k, v in e.attrs.items()}
        if not a.get("cmd"):
            raise LaunchError(f"{scope.file}: <executable> needs cmd")
        cmd = [*shlex.split(a.get("launch-prefix", "")), *shlex.split(a["cmd"]),
               *shlex.split(a.get("args", ""))]
        env = dict(scope.env)
        for c in e.children:
            if c.tag != "env" or "name" not in c.attrs:
                raise LaunchError(f"{scope.file}: <executable> child <{c.tag}> is not "
                                  "supported here (env name/value)")
            env[substitute(c.attrs["name"], scope)] = substitute(c.attrs.get("value", ""),
                                                                 scope)
        return Process(a.get("name") or Path(cmd[0]).name, cmd, env,
                       a.get("cwd"), scope.delay, **_respawn(a, scope))


def _required(e: Entity, name: str, scope: Scope) -> str:
    if name not in e.attrs:
        raise LaunchError(f"{scope.file}: <{e.tag}> needs {name}")
    return e.attrs[name]


def _number(text: str, kind, what: str, scope: Scope):
    try:
        return kind(text)
    except ValueError:
        raise LaunchError(f"{scope.file}: {what}: {text!r} is not a number") from None


def _respawn(a: dict[str, str], scope: Scope) -> dict:
    """ExecuteProcess's output, respawn, respawn_delay [s] and respawn_max_retries."""
    out = {"respawn": typed_bool(a.get("respawn", "false"), f"{scope.file}: respawn"),
           "output": a.get("output", "log")}
    if out["output"] not in ("screen", "log", "both"):
        raise LaunchError(f"{scope.file}: output={out['output']!r}: here screen, log or "
                          "both (launch's own_log and full write per-process log files)")
    if "respawn_delay" in a:
        out["respawn_delay"] = _number(a["respawn_delay"], float, "respawn_delay", scope)
    if "respawn_max_retries" in a:
        out["respawn_max_retries"] = _number(a["respawn_max_retries"], int,
                                             "respawn_max_retries", scope)
    return out


def join_namespace(outer: str, inner: str) -> str:
    """launch_ros's namespace rule: an absolute inner namespace replaces the outer one."""
    if inner.startswith("/"):
        return inner.rstrip("/") or ""
    parts = [p for p in (outer.strip("/"), inner.strip("/")) if p]
    return "/" + "/".join(parts) if parts else ""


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
