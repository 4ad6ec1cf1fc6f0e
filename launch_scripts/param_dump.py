"""param_dump.py: a running node's parameters as `ros2 param dump` YAML, with rclpy only (no ros2cli).

Asks the node's own services: list_parameters (every name), then get_parameters, and writes
    /ns/node:
      ros__parameters:
        sim:
          rate_hz: 60.0
the form `ros2 param dump` writes (dotted names nested), which `--params-file` loads back.
The file is written to a temporary name beside the target and renamed, so it is never left
half-written; nothing is written if the node does not answer.

Usage (after `source launch_scripts/env.sh`):
    .venv/bin/python launch_scripts/param_dump.py /cloth_sim [--output FILE] [--timeout S]
    target/release/cloth_node --ros-args --params-file FILE      # loads it back
Exit status: 0 written, 1 the node did not answer, 2 bad arguments.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

import yaml


def _insert(tree: dict, dotted: str, value) -> None:
    """Nests `a.b.c` as tree[a][b][c], as ros2param's dump does."""
    *parents, leaf = dotted.split(".")
    for p in parents:
        tree = tree.setdefault(p, {})
    tree[leaf] = value


def _python_value(pv):
    """An rcl_interfaces/ParameterValue as a plain Python value (lists for arrays)."""
    from rclpy.parameter import parameter_value_to_python

    v = parameter_value_to_python(pv)
    if isinstance(v, (bytes, bytearray)):
        return list(v)
    if not isinstance(v, (str, bool, int, float, type(None))):
        return list(v)
    return v


def fetch(node_fqn: str, timeout: float) -> dict[str, object]:
    """Every parameter of node_fqn, name -> value, from its list/get_parameters services."""
    import rclpy
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor
    from rcl_interfaces.srv import GetParameters, ListParameters

    ctx = Context()
    rclpy.init(context=ctx)
    node = rclpy.create_node("param_dump", context=ctx)
    executor = SingleThreadedExecutor(context=ctx)
    executor.add_node(node)
    try:
        deadline = time.monotonic() + timeout

        def call(srv_type, name, request):
            client = node.create_client(srv_type, name)
            if not client.wait_for_service(timeout_sec=max(0.1, deadline - time.monotonic())):
                raise TimeoutError(f"service {name} is not available")
            while time.monotonic() < deadline:
                fut = client.call_async(request)
                executor.spin_until_future_complete(fut, timeout_sec=max(0.05, min(2.0, deadline - time.monotonic())))
                if fut.done() and fut.result() is not None:
                    return fut.result()
                client.remove_pending_request(fut)
            raise TimeoutError(f"service {name} did not answer within {timeout} s")

        base = node_fqn.rstrip("/")
        names = list(call(ListParameters, f"{base}/list_parameters", ListParameters.Request()).result.names)
        request = GetParameters.Request()
        request.names = names
        values = call(GetParameters, f"{base}/get_parameters", request).values
        if len(values) != len(names):
            raise RuntimeError(f"get_parameters answered {len(values)} values for {len(names)} names")
        return {n: _python_value(v) for n, v in zip(names, values)}
    finally:
        executor.shutdown()
        node.destroy_node()
        rclpy.shutdown(context=ctx)


def dump_yaml(node_fqn: str, params: dict[str, object]) -> str:
    """`ros2 param dump` YAML of params for node_fqn."""
    tree: dict = {}
    for name in sorted(params):
        _insert(tree, name, params[name])
    return yaml.dump({node_fqn: {"ros__parameters": tree}}, default_flow_style=False, sort_keys=True)


def write_atomically(path: Path, text: str) -> None:
    """Writes text to path through a temporary file in the same folder and a rename."""
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", dir=path.parent)
    try:
        with os.fdopen(fd, "w") as f:
            f.write(text)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def main(argv: list[str]) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("node", help="fully qualified node name, e.g. /cloth_sim or /dancer/cloth_sim")
    ap.add_argument("--output", "-o", type=Path, help="file to write (default: stdout)")
    ap.add_argument("--timeout", type=float, default=15.0, help="seconds to wait for the node (default 15)")
    args = ap.parse_args(argv)
    if not args.node.startswith("/") or args.node.endswith("/") and args.node != "/":
        ap.error(f"node {args.node!r} must be a fully qualified name such as /cloth_sim")
    if args.output is not None and not args.output.parent.is_dir():
        ap.error(f"--output {args.output}: folder {args.output.parent} does not exist")
    try:
        params = fetch(args.node, args.timeout)
    except (TimeoutError, RuntimeError) as e:
        print(f"param_dump: {args.node}: {e}", file=sys.stderr)
        return 1
    text = dump_yaml(args.node, params)
    if args.output is None:
        sys.stdout.write(text)
    else:
        write_atomically(args.output, text)
        print(f"param_dump: {len(params)} parameters of {args.node} written to {args.output}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
