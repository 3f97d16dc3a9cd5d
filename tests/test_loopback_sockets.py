"""In LOCALHOST mode every UDP socket of the graph's processes is bound to the loopback:
none listens on 0.0.0.0 (or ::), where a remote host could send to it. RustDDS binds to
the wildcard whatever networks it is given; nodes/src/os_shim.rs binds to 127.0.0.1."""

from __future__ import annotations

import os
from pathlib import Path

from helpers.procs import NODES


def socket_inodes(pid: int) -> set[int]:
    inodes = set()
    for fd in Path(f"/proc/{pid}/fd").iterdir():
        try:
            target = os.readlink(fd)
        except OSError:
            continue
        if target.startswith("socket:["):
            inodes.add(int(target[len("socket:["):-1]))
    return inodes


def udp_sockets() -> dict[int, str]:
    """inode -> local address (hex, as the kernel prints it) of every UDP socket."""
    found = {}
    for table in ("/proc/net/udp", "/proc/net/udp6"):
        if not Path(table).exists():
            continue
        for line in Path(table).read_text().splitlines()[1:]:
            cols = line.split()
            found[int(cols[9])] = cols[1]
    return found


def is_loopback(local: str) -> bool:
    address = local.split(":")[0]
    if len(address) == 8:  # IPv4, little-endian hex
        return address == "0100007F"
    return address == "00000000000000000000000001000000"  # ::1


def test_every_dds_socket_of_the_graph_is_bound_to_the_loopback(launch, tmp_path):
    run = launch(["--duration-s", "120", "--record", str(tmp_path / "bag")])
    everyone = {*NODES, "recorder"}
    up = run.wait_for(lambda: set(run.pids()) == everyone and "graph matched" in run.log("quarter_car"))
    assert up, "the graph did not come up:\n" + run.diagnostics()
    pids = run.pids()
    try:
        table = udp_sockets()
        for node in sorted(everyone):
            ours = {i: table[i] for i in socket_inodes(pids[node]) if i in table}
            print(node, sorted(ours.values()))
            # A participant has two discovery and two user-traffic listeners and a sender.
            assert len(ours) >= 5, f"{node}: only {len(ours)} UDP sockets found: {ours}"
            wide = [a for a in ours.values() if not is_loopback(a)]
            assert not wide, f"{node} has UDP sockets not bound to the loopback: {wide}"
    finally:
        assert not run.stop(), "processes left behind"
