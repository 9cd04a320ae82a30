"""``ros2 service call``, ``ros2 action send_goal`` and ``ros2 param list|get|set|dump``:
requests built from YAML on the command line, answers printed as ros2cli prints them."""
from __future__ import annotations

import yaml
from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
from rcl_interfaces.srv import GetParameters, ListParameters, SetParameters
from rclpy.action import ActionClient

from tail_ilc_bringup.ros2cli.graph import node_names, spin
from tail_ilc_bringup.ros2cli.message_yaml import (
    message_class,
    message_to_yaml,
    parse_values,
    set_message_fields,
)


def _wait(executor, future, timeout: float, what: str):
    if not spin(executor, timeout, future.done):
        raise TimeoutError(f"{what}: no answer within {timeout} s")
    return future.result()


def service_call(node, executor, args) -> int:
    cls = message_class(args.type)
    request = cls.Request()
    set_message_fields(request, parse_values(args.values))
    client = node.create_client(cls, args.service)
    if not spin(executor, args.timeout, client.service_is_ready):
        raise TimeoutError(f"service {args.service!r} not available within {args.timeout} s")
    print(f"requester: making request: {type(request).__module__}.{type(request).__name__}\n"
          + message_to_yaml(request, True), flush=True)
    response = _wait(executor, client.call_async(request), args.timeout, args.service)
    print("response:\n" + message_to_yaml(response, args.no_arr, args.truncate_length))
    return 0


def send_goal(node, executor, args) -> int:
    cls = message_class(args.type)
    goal = cls.Goal()
    set_message_fields(goal, parse_values(args.goal))
    client = ActionClient(node, cls, args.action)
    if not spin(executor, args.timeout, client.server_is_ready):
        raise TimeoutError(f"action {args.action!r} not available within {args.timeout} s")
    print("Waiting for an action server to become available...\nSending goal:\n"
          + message_to_yaml(goal, True), flush=True)

    def on_feedback(msg) -> None:
        print("Feedback:\n" + message_to_yaml(msg.feedback, args.no_arr), flush=True)

    handle = _wait(executor, client.send_goal_async(
        goal, feedback_callback=on_feedback if args.feedback else None), args.timeout,
        args.action)
    if not handle.accepted:
        print("Goal was rejected.")
        return 1
    print(f"Goal accepted with ID: {bytes(handle.goal_id.uuid).hex()}\n", flush=True)
    result = _wait(executor, handle.get_result_async(), args.result_timeout, args.action)
    print("Result:\n" + message_to_yaml(result.result, args.no_arr, args.truncate_length))
    status = {4: "SUCCEEDED", 5: "CANCELED", 6: "ABORTED"}.get(result.status,
                                                              str(result.status))
    print(f"Goal finished with status: {status}")
    return 0 if status == "SUCCEEDED" else 1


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


def list_parameters(node, executor, target: str, timeout: float) -> list[str]:
    client = _param_service(node, executor, target, "list_parameters", ListParameters, timeout)
    res = _wait(executor, client.call_async(ListParameters.Request()), timeout, target)
    return sorted(res.result.names)


def get_parameters(node, executor, target: str, names: list[str], timeout: float) -> dict:
    client = _param_service(node, executor, target, "get_parameters", GetParameters, timeout)
    res = _wait(executor, client.call_async(GetParameters.Request(names=names)), timeout,
                target)
    return {n: _value(v) for n, v in zip(names, res.values, strict=True)}


def param(node, executor, args) -> int:
    targets = [args.node] if getattr(args, "node", None) else node_names(node)
    if args.param_verb == "list":
        for target in targets:
            print(f"{target}:")
            for name in list_parameters(node, executor, target, args.timeout):
                print(f"  {name}")
        return 0
    if args.param_verb == "get":
        value = get_parameters(node, executor, args.node, [args.name], args.timeout)[args.name]
        if value is None:
            print("Parameter not set.")
            return 1
        kind = {bool: "Boolean", int: "Integer", float: "Double", str: "String",
                list: "List"}[type(value)]
        print(f"{kind} value is: {value}")
        return 0
    if args.param_verb == "set":
        client = _param_service(node, executor, args.node, "set_parameters", SetParameters,
                                args.timeout)
        res = _wait(executor, client.call_async(SetParameters.Request(parameters=[
            Parameter(name=args.name, value=parameter_value(args.value))])), args.timeout,
            args.node)
        result = res.results[0]
        if result.successful:
            print("Set parameter successful")
            return 0
        print(f"Setting parameter failed: {result.reason}")
        return 1
    # dump: a params file of the node, reusable with --params-file
    names = list_parameters(node, executor, args.node, args.timeout)
    values = get_parameters(node, executor, args.node, names, args.timeout)
    print(yaml.safe_dump({args.node: {"ros__parameters": values}}, sort_keys=True), end="")
    return 0
