"""Which address the node advertises to the ROS master (``ROS_IP`` / ``ROS_HOSTNAME``).

A ROS 1 node tells the master a URI for its XML-RPC and TCPROS servers; other nodes
connect to that URI. By default rospy puts the machine's hostname there, and a hostname
the other machines cannot resolve is the classic ROS 1 failure: everything registers,
nothing connects. So before rospy starts:

* ``ROS_IP`` set: it must be an IP address (it is what rospy advertises).
* else ``ROS_HOSTNAME`` set: it must resolve here; an unresolvable one is refused with
  the advice to set ``ROS_IP``.
* else: ``ROS_IP`` is set to the local address that routes to the master — ``127.0.0.1``
  for a master on this machine's loopback — so the advertised URI is reachable from
  wherever the master is.
"""

from __future__ import annotations

import ipaddress
import socket
from collections.abc import MutableMapping
from urllib.parse import urlsplit

DEFAULT_MASTER_URI = "http://localhost:11311"


class RosNetworkError(ValueError):
    """ROS_MASTER_URI, ROS_IP or ROS_HOSTNAME cannot work; the message says which."""


def master_address(master_uri: str) -> tuple[str, int]:
    parts = urlsplit(master_uri)
    if parts.scheme != "http" or not parts.hostname:
        raise RosNetworkError(f"ROS_MASTER_URI must look like http://HOST:PORT, not {master_uri!r}")
    try:
        port = parts.port or 11311
    except ValueError:
        raise RosNetworkError(f"ROS_MASTER_URI has a bad port: {master_uri!r}") from None
    return parts.hostname, port


def _resolve(host: str) -> list[str]:
    try:
        infos = socket.getaddrinfo(host, None, proto=socket.IPPROTO_TCP)
    except (socket.gaierror, UnicodeError):
        return []
    return [str(info[4][0]) for info in infos]


def route_to(host: str, port: int) -> str:
    """The local address this machine would use to reach ``host:port`` (no packet is
    sent: connecting a UDP socket only picks the route)."""
    addresses = _resolve(host)
    if not addresses:
        raise RosNetworkError(
            f"the master's host {host!r} (ROS_MASTER_URI) does not resolve on this machine"
        )
    address = addresses[0]
    if ipaddress.ip_address(address).is_loopback:
        return "::1" if ":" in address else "127.0.0.1"
    family = socket.AF_INET6 if ":" in address else socket.AF_INET
    with socket.socket(family, socket.SOCK_DGRAM) as probe:
        try:
            probe.connect((address, port))
        except OSError as exc:
            raise RosNetworkError(f"no route to the master at {host}:{port}: {exc}") from exc
        return str(probe.getsockname()[0])


def configure_ros_network(environ: MutableMapping[str, str]) -> str:
    """Check (and if needed set) ``ROS_IP`` / ``ROS_HOSTNAME`` in ``environ`` before rospy
    reads them; returns the address the node will advertise."""
    master_uri = environ.get("ROS_MASTER_URI") or DEFAULT_MASTER_URI
    environ["ROS_MASTER_URI"] = master_uri
    host, port = master_address(master_uri)
    ros_ip = environ.get("ROS_IP", "").strip()
    if ros_ip:
        try:
            ipaddress.ip_address(ros_ip)
        except ValueError:
            raise RosNetworkError(
                f"ROS_IP must be an IP address, not {ros_ip!r} (use ROS_HOSTNAME for a name)"
            ) from None
        return ros_ip
    hostname = environ.get("ROS_HOSTNAME", "").strip()
    if hostname:
        if not _resolve(hostname):
            raise RosNetworkError(
                f"ROS_HOSTNAME={hostname!r} does not resolve on this machine, so no other "
                "node could reach this one; set ROS_IP to this machine's address instead"
            )
        return hostname
    advertised = route_to(host, port)
    environ["ROS_IP"] = advertised
    return advertised
