"""``railsim param set NODE NAME VALUE`` / ``railsim param get NODE NAME``: like ``ros2 param``,
through the node's /NODE/set_parameters and /NODE/get_parameters services."""
from __future__ import annotations

import sys

import yaml


def _value(text):
    try:
        v = yaml.safe_load(text)
    except yaml.YAMLError:
        v = text
    return text if v is None else v


def _call(node_name, make_request, srv_type, service, timeout):
    from .nodes import common  # noqa: F401  (DDS environment defaults)
    import rclpy
    rclpy.init()
    node = rclpy.create_node("railsim_param_client")
    try:
        name = node_name if node_name.startswith("/") else "/" + node_name
        cli = node.create_client(srv_type, f"{name}/{service}")
        if not cli.wait_for_service(timeout_sec=timeout):
            print(f"railsim param: node {name} not found (no {name}/{service} service within {timeout:g} s)",
                  file=sys.stderr)
            return None
        fut = cli.call_async(make_request())
        rclpy.spin_until_future_complete(node, fut, timeout_sec=timeout)
        if not fut.done():
            print(f"railsim param: no answer from {name} within {timeout:g} s", file=sys.stderr)
            return None
        return fut.result()
    finally:
        node.destroy_node()
        rclpy.shutdown()


def set_param(node_name, pname, text, timeout=5.0):
    from rcl_interfaces.srv import SetParameters
    from rclpy.parameter import Parameter
    value = _value(text)

    def req():
        r = SetParameters.Request()
        r.parameters = [Parameter(pname, value=value).to_parameter_msg()]
        return r
    res = _call(node_name, req, SetParameters, "set_parameters", timeout)
    if res is None:
        return 1
    r = res.results[0]
    if r.successful:
        print(f"Set parameter {pname} = {value!r} on {node_name}: successful")
        return 0
    print(f"Setting parameter {pname} on {node_name} failed: {r.reason}", file=sys.stderr)
    return 1


def get_param(node_name, pname, timeout=5.0):
    from rcl_interfaces.srv import GetParameters
    from rclpy.parameter import parameter_value_to_python

    def req():
        r = GetParameters.Request()
        r.names = [pname]
        return r
    res = _call(node_name, req, GetParameters, "get_parameters", timeout)
    if res is None:
        return 1
    if not res.values or res.values[0].type == 0:
        print(f"railsim param: {node_name} has no parameter {pname}", file=sys.stderr)
        return 1
    print(parameter_value_to_python(res.values[0]))
    return 0
