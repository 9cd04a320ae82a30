"""Node names of the running graph, as ros2cli writes them (``/ns/name``)."""
from __future__ import annotations


def node_names(node, include_hidden: bool = True) -> list[str]:
    """Fully qualified names of the graph's nodes, this one left out (and hidden ones,
    whose name starts with '_', unless ``include_hidden``)."""
    out = []
    for name, ns in node.get_node_names_and_namespaces():
        full = (ns.rstrip("/") + "/" + name) if ns != "/" else "/" + name
        if not name.startswith("_ros2cli_") and (include_hidden or not name.startswith("_")):
            out.append(full)
    return sorted(set(out))


def split_node_name(full: str) -> tuple[str, str]:
    """'/ns/name' -> ('name', '/ns')."""
    full = full if full.startswith("/") else "/" + full
    ns, _, name = full.rpartition("/")
    return name, ns or "/"


def service_servers(node, services: list[str]) -> dict[str, list[str]]:
    """Fully qualified service name -> the nodes of the graph (this one included) that
    serve it, by asking every node for its services (rclpy has no per-service query in
    Jazzy). A service two nodes serve reaches either; a client cannot tell which."""
    return _endpoints(node, services, node.get_service_names_and_types_by_node)


def service_clients(node, services: list[str]) -> dict[str, list[str]]:
    """Fully qualified service name -> the nodes of the graph holding a client of it."""
    return _endpoints(node, services, node.get_client_names_and_types_by_node)


def _endpoints(node, services: list[str], by_node) -> dict[str, list[str]]:
    wanted = {s: [] for s in services}
    for name, ns in node.get_node_names_and_namespaces():
        try:
            served = by_node(name, ns)
        except Exception:  # noqa: BLE001 - a node gone between the two calls
            continue
        full = (ns.rstrip("/") + "/" + name) if ns != "/" else "/" + name
        for service, _types in served:
            if service in wanted and full not in wanted[service]:
                wanted[service].append(full)
    return wanted
