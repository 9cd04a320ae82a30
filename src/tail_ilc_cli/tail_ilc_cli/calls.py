"""``ros2 service call``, ``ros2 action send_goal`` and ``ros2 param
list|get|set|dump|describe|delete|load``:
requests built from YAML on the command line, answers printed as ros2cli prints them."""
from __future__ import annotations

import math
import sys
import time

import yaml
from action_msgs.msg import GoalStatus
from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
from rcl_interfaces.srv import DescribeParameters, GetParameters, ListParameters, SetParameters
from rclpy.action import ActionClient
from rclpy.parameter import parameter_dict_from_yaml_file
from rclpy.parameter_client import AsyncParameterClient

from tail_ilc_cli.graph import spin
from tail_ilc_cli.message_yaml import (
    message_class,
    message_to_yaml,
    parse_values,
    set_message_fields,
)
from tail_ilc_common.graph_names import node_names


def _wait(executor, future, timeout: float | None, what: str):
    if not spin(executor, math.inf if timeout is None else timeout, future.done):
        raise TimeoutError(f"{what}: no answer within {timeout} s")
    return future.result()


def _values(args, positional: str) -> str:
    """The YAML of the request or goal: the argument, or all of stdin with --stdin (for
    requests longer than the kernel's argument limit)."""
    return sys.stdin.read() if args.stdin else getattr(args, positional)


def _wait_ready(executor, ready, timeout: float | None, what: str) -> None:
    if not ready():
        print(what, flush=True)
        if not spin(executor, math.inf if timeout is None else timeout, ready):
            raise TimeoutError(f"not available within {timeout} s (--wait-timeout)")


def service_call(node, executor, args) -> int:
    """ros2cli's call: the request and the response printed as their repr; -r repeats."""
    if args.rate is not None and args.rate <= 0:
        raise ValueError("rate must be greater than zero")
    cls = message_class(args.service_type)
    request = cls.Request()
    set_message_fields(request, parse_values(_values(args, "values")))
    client = node.create_client(cls, args.service_name)
    _wait_ready(executor, client.service_is_ready, args.wait_timeout,
                "waiting for service to become available...")
    while True:
        print(f"requester: making request: {request!r}\n", flush=True)
        last = time.monotonic()
        response = _wait(executor, client.call_async(request), None, args.service_name)
        print(f"response:\n{response!r}\n", flush=True)
        if args.rate is None:
            return 0
        spin(executor, max(last + 1.0 / args.rate - time.monotonic(), 0.0))


def send_goal(node, executor, args) -> int:
    """ros2cli's send_goal: goal, feedback (-f) and result as YAML; a goal still running
    when this ends (Ctrl-C) is canceled, as ros2cli does in its ``finally``."""
    cls = message_class(args.action_type)
    goal = cls.Goal()
    set_message_fields(goal, parse_values(_values(args, "goal")))
    client = ActionClient(node, cls, args.action_name)
    print("Waiting for an action server to become available...", flush=True)
    _wait_ready(executor, client.server_is_ready, args.wait_timeout, "")

    def on_feedback(msg) -> None:
        print(f"Feedback:\n    {message_to_yaml(msg.feedback)}", flush=True)

    print(f"Sending goal:\n     {message_to_yaml(goal)}", flush=True)
    handle = None
    try:
        handle = _wait(executor, client.send_goal_async(
            goal, feedback_callback=on_feedback if args.feedback else None), None,
            args.action_name)
        if not handle.accepted:
            print("Goal was rejected.")
            handle = None
            return 0
        print(f"Goal accepted with ID: {bytes(handle.goal_id.uuid).hex()}\n", flush=True)
        result = _wait(executor, handle.get_result_async(), None, args.action_name)
        handle = None
        print(f"Result:\n    {message_to_yaml(result.result)}")
        print(f"Goal finished with status: {STATUS.get(result.status, 'UNKNOWN')}")
        return 0
    finally:
        if handle is not None:
            print("Canceling goal...", flush=True)
            answer = _wait(executor, handle.cancel_goal_async(), 10.0, args.action_name)
            canceling = [g.goal_id for g in answer.goals_canceling]
            print("Goal canceled." if canceling == [handle.goal_id] else
                  "Failed to cancel goal", flush=True)


STATUS = {GoalStatus.STATUS_ACCEPTED: "ACCEPTED", GoalStatus.STATUS_EXECUTING: "EXECUTING",
          GoalStatus.STATUS_CANCELING: "CANCELING", GoalStatus.STATUS_SUCCEEDED: "SUCCEEDED",
          GoalStatus.STATUS_CANCELED: "CANCELED", GoalStatus.STATUS_ABORTED: "ABORTED"}


# ---- parameters ---------------------------------------------------------------------
def _value(v: ParameterValue):
    t = v.type
    return {ParameterType.PARAMETER_BOOL: lambda: v.bool_value,
            ParameterType.PARAMETER_INTEGER: lambda: v.integer_value,
            ParameterType.PARAMETER_DOUBLE: lambda: v.double_value,
            ParameterType.PARAMETER_STRING: lambda: v.string_value,
            ParameterType.PARAMETER_BYTE_ARRAY: lambda: list(v.byte_array_value),
            ParameterType.PARAMETER_BOOL_ARRAY: lambda: list(v.bool_array_value),
            ParameterType.PARAMETER_INTEGER_ARRAY: lambda: list(v.integer_array_value),
            ParameterType.PARAMETER_DOUBLE_ARRAY: lambda: list(v.double_array_value),
            ParameterType.PARAMETER_STRING_ARRAY: lambda: list(v.string_array_value),
            }.get(t, lambda: None)()


def parameter_value(text: str) -> ParameterValue:
    """A value from the command line, typed as ros2 param set types it (YAML)."""
    value = yaml.safe_load(text)
    if isinstance(value, bool):
        return ParameterValue(type=ParameterType.PARAMETER_BOOL, bool_value=value)
    if isinstance(value, int):
        return ParameterValue(type=ParameterType.PARAMETER_INTEGER, integer_value=value)
    if isinstance(value, float):
        return ParameterValue(type=ParameterType.PARAMETER_DOUBLE, double_value=value)
    if isinstance(value, list) and value and all(isinstance(v, bool) for v in value):
        return ParameterValue(type=ParameterType.PARAMETER_BOOL_ARRAY, bool_array_value=value)
    if isinstance(value, list) and value and all(isinstance(v, int) for v in value):
        return ParameterValue(type=ParameterType.PARAMETER_INTEGER_ARRAY,
                              integer_array_value=value)
    if isinstance(value, list) and value and all(isinstance(v, (int, float)) for v in value):
        return ParameterValue(type=ParameterType.PARAMETER_DOUBLE_ARRAY,
                              double_array_value=[float(v) for v in value])
    if isinstance(value, list) and all(isinstance(v, str) for v in value):
        return ParameterValue(type=ParameterType.PARAMETER_STRING_ARRAY,
                              string_array_value=value)
    return ParameterValue(type=ParameterType.PARAMETER_STRING, string_value=text)


def _param_service(node, executor, target: str, kind: str, srv, timeout: float):
    if target not in node_names(node):
        raise LookupError(f"Node not found: {target!r}")
    client = node.create_client(srv, f"{target}/{kind}")
    if not spin(executor, timeout, client.service_is_ready):
        raise TimeoutError(f"{target}/{kind} not available within {timeout} s")
    return client


def list_parameters(node, executor, target: str, timeout: float, prefixes=()) -> list[str]:
    """The node's parameter names, sorted (only those under ``prefixes``, if any)."""
    client = _param_service(node, executor, target, "list_parameters", ListParameters, timeout)
    res = _wait(executor, client.call_async(ListParameters.Request(prefixes=list(prefixes))),
                timeout, target)
    return sorted(res.result.names)


def parameter_types(node, executor, target: str, names: list[str], timeout: float
                    ) -> dict[str, str]:
    """name -> its type as ros2param names it ('double', 'string array', ...)."""
    client = _param_service(node, executor, target, "describe_parameters",
                            DescribeParameters, timeout)
    res = _wait(executor, client.call_async(DescribeParameters.Request(names=names)),
                timeout, target)
    return {d.name: TYPE_NAMES.get(d.type, str(d.type)) for d in res.descriptors}


def get_parameters(node, executor, target: str, names: list[str], timeout: float) -> dict:
    client = _param_service(node, executor, target, "get_parameters", GetParameters, timeout)
    res = _wait(executor, client.call_async(GetParameters.Request(names=names)), timeout,
                target)
    return {n: _value(v) for n, v in zip(names, res.values, strict=True)}


LABELS = {ParameterType.PARAMETER_BOOL: ("Boolean value is:", "bool_value"),
          ParameterType.PARAMETER_INTEGER: ("Integer value is:", "integer_value"),
          ParameterType.PARAMETER_DOUBLE: ("Double value is:", "double_value"),
          ParameterType.PARAMETER_STRING: ("String value is:", "string_value"),
          ParameterType.PARAMETER_BYTE_ARRAY: ("Byte values are:", "byte_array_value"),
          ParameterType.PARAMETER_BOOL_ARRAY: ("Boolean values are:", "bool_array_value"),
          ParameterType.PARAMETER_INTEGER_ARRAY: ("Integer values are:", "integer_array_value"),
          ParameterType.PARAMETER_DOUBLE_ARRAY: ("Double values are:", "double_array_value"),
          ParameterType.PARAMETER_STRING_ARRAY: ("String values are:", "string_array_value")}


def absolute(node_name: str) -> str:
    """ros2cli's get_absolute_node_name: 'mmpa_sim' is '/mmpa_sim'."""
    return node_name if node_name.startswith("/") else "/" + node_name


def _wait_for_node(node, executor, name: str, timeout: float, include_hidden: bool) -> str:
    """The absolute name of node ``name`` once the graph lists it (ros2cli's
    wait_for_node), LookupError 'Node not found' after ``timeout`` s."""
    target = absolute(name)
    if not spin(executor, timeout, lambda: target in node_names(node, include_hidden)):
        raise LookupError("Node not found")
    return target


def param_get(node, executor, args) -> int:
    """ros2 param get: the value with ros2cli's label ('Double values are: [...]'),
    'Parameter not set' for a name the node does not have."""
    target = _wait_for_node(node, executor, args.node, args.timeout, include_hidden=True)
    client = _param_service(node, executor, target, "get_parameters", GetParameters, 10.0)
    res = _wait(executor, client.call_async(GetParameters.Request(names=[args.name])), 10.0,
                target)
    if not res.values or res.values[0].type == ParameterType.PARAMETER_NOT_SET:
        print("Parameter not set." if res.values else "Parameter not set", file=sys.stderr)
        return 1
    value = res.values[0]
    if value.type not in LABELS:
        raise ValueError(f"Unknown parameter type '{value.type}'")
    label, attr = LABELS[value.type]
    shown = getattr(value, attr)
    shown = shown.tolist() if hasattr(shown, "tolist") else shown
    print(shown if args.hide_type else f"{label} {shown}")
    return 0


TYPE_NAMES = {ParameterType.PARAMETER_BOOL: "boolean", ParameterType.PARAMETER_INTEGER:
              "integer", ParameterType.PARAMETER_DOUBLE: "double",
              ParameterType.PARAMETER_STRING: "string",
              ParameterType.PARAMETER_BYTE_ARRAY: "byte array",
              ParameterType.PARAMETER_BOOL_ARRAY: "boolean array",
              ParameterType.PARAMETER_INTEGER_ARRAY: "integer array",
              ParameterType.PARAMETER_DOUBLE_ARRAY: "double array",
              ParameterType.PARAMETER_STRING_ARRAY: "string array",
              ParameterType.PARAMETER_NOT_SET: "not set"}


def _parameter_client(node, executor, args) -> AsyncParameterClient:
    """rclpy's AsyncParameterClient of the node ``args.node`` (waited for --timeout s, as
    ros2cli's wait_for_node; its services 5 s)."""
    target = _wait_for_node(node, executor, args.node, args.timeout, args.include_hidden_nodes)
    client = AsyncParameterClient(node, target)
    if not client.wait_for_services(timeout_sec=5.0):
        raise TimeoutError("Wait for service timed out waiting for parameter services for "
                           f"node {target}")
    return client


def param_describe(node, executor, args) -> int:
    """ros2 param describe: each parameter's type, description and constraints."""
    client = _parameter_client(node, executor, args)
    res = _wait(executor, client.describe_parameters(args.names), 10.0, args.node)
    for d in res.descriptors:
        print("Parameter name:", d.name)
        print("  Type:", TYPE_NAMES.get(d.type, str(d.type)))
        if d.description:
            print("  Description:", d.description)
        print("  Constraints:")
        if d.read_only:
            print("    Read only: true")
        ranges = list(d.floating_point_range) + list(d.integer_range)
        if ranges:
            print("    Min value:", ranges[0].from_value)
            print("    Max value:", ranges[0].to_value)
            if ranges[0].step:
                print("    Step:", ranges[0].step)
        if d.additional_constraints:
            print("    Additional constraints:", d.additional_constraints)
    return 0


def _print_result(result, done: str, failed: str) -> int:
    """ros2cli's line for one set result: '<done>[: reason]' or, on stderr, '<failed>..';
    0, the exit code ros2param gives either way."""
    text = (done if result.successful else failed) + (f": {result.reason}" if result.reason
                                                      else "")
    print(text, file=sys.stdout if result.successful else sys.stderr)
    return 0


def param_delete(node, executor, args) -> int:
    """ros2 param delete: the parameter undeclared (a node refuses it for a declared,
    statically typed one, and says why)."""
    client = _parameter_client(node, executor, args)
    res = _wait(executor, client.delete_parameters([args.name]), 10.0, args.node)
    return _print_result(res.results[0], "Deleted parameter successfully",
                         "Deleting parameter failed")


def param_load(node, executor, args) -> int:
    """ros2 param load: a parameter file's values for the node (its own name's section,
    and '/**' unless --no-use-wildcard; another node's section is left out, where
    ros2cli would apply it too), one line per parameter."""
    client = _parameter_client(node, executor, args)
    try:  # the node's own section only (rclpy's load_parameter_file takes every node's)
        values = parameter_dict_from_yaml_file(args.parameter_file, not args.no_use_wildcard,
                                               target_nodes=[absolute(args.node)])
    except (OSError, RuntimeError, yaml.YAMLError) as exc:
        raise ValueError(f"{args.parameter_file}: {exc}") from exc
    res = _wait(executor, client.set_parameters(list(values.values())), 10.0, args.node)
    for name, r in zip(values, res.results, strict=True):
        _print_result(r, f"Set parameter {name} successful", f"Set parameter {name} failed")
    return 0


def param_set(node, executor, args) -> int:
    client = _param_service(node, executor, args.node, "set_parameters", SetParameters,
                            args.timeout)
    res = _wait(executor, client.call_async(SetParameters.Request(parameters=[
        Parameter(name=args.name, value=parameter_value(args.value))])), args.timeout,
        args.node)
    return _print_result(res.results[0], "Set parameter successful",
                         "Setting parameter failed")
