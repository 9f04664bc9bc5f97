"""etv-run --foxglove: a WebSocket client reads the advertisements, decodes what the bag holds."""

from __future__ import annotations

import asyncio
import json
import os
import socket
import struct
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from conftest import finish, next_domain_id

from etv_bag.bag_reader import read_bag
from etv_bag.live import LiveError, parse_address
from etv_core import contract

SUBPROTOCOL = "foxglove.sdk.v1"
WANTED = (contract.ANGLE, contract.VOLTAGE)
MESSAGE_DATA = 0x01  # binary opcode: uint32 subscription id, uint64 log time, payload


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


async def _watch(port: int, deadline: float) -> tuple[dict, dict]:
    """Connect (retrying until the server is up), read the advertisements, subscribe to
    WANTED and collect ``(log_time, value)`` per topic until the server closes."""
    import websockets

    while True:
        try:
            ws = await websockets.connect(f"ws://127.0.0.1:{port}", subprotocols=[SUBPROTOCOL])
            break
        except OSError:
            if time.monotonic() > deadline:
                raise
            await asyncio.sleep(0.1)
    channels: dict[str, dict] = {}
    received: dict[str, list] = {t: [] for t in WANTED}
    by_sub: dict[int, str] = {}
    async with ws:
        try:
            while time.monotonic() < deadline:
                frame = await asyncio.wait_for(
                    ws.recv(), timeout=max(0.1, deadline - time.monotonic())
                )
                if isinstance(frame, str):
                    msg = json.loads(frame)
                    if msg["op"] == "advertise":
                        channels.update({c["topic"]: c for c in msg["channels"]})
                        subs = [
                            {"id": i, "channelId": channels[t]["id"]}
                            for i, t in enumerate(WANTED)
                            if t in channels and i not in by_sub
                        ]
                        by_sub.update({s["id"]: WANTED[s["id"]] for s in subs})
                        if subs:
                            await ws.send(json.dumps({"op": "subscribe", "subscriptions": subs}))
                elif frame[0] == MESSAGE_DATA:
                    sub, log_time = struct.unpack_from("<IQ", frame, 1)
                    payload = frame[13:]
                    assert payload[:4] == b"\x00\x01\x00\x00"  # CDR little endian
                    received[by_sub[sub]].append(
                        (log_time, struct.unpack_from("<d", payload, 4)[0])
                    )
        except websockets.ConnectionClosed:
            pass  # the run ended and the server stopped
    return channels, received


@pytest.mark.parametrize("mode", ["lockstep", "realtime"])
def test_foxglove_live_view(tmp_path, mode):
    """One process: the live view is what is tested (a realtime run of one process per node
    on a loaded machine tests the machine: ``test_run.py::test_many_processes``)."""
    port = _free_port()
    out = tmp_path / mode
    cmd = [
        str(Path(sys.executable).parent / "etv-run"),
        *("--scenario", "paper", "--mode", mode, "--processes", "one"),
        *("--duration", "3.0", "--out", str(out), "--no-plots", "--quiet"),
        *("--domain-id", str(next_domain_id()), "--foxglove", f"127.0.0.1:{port}"),
    ]
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    proc = subprocess.Popen(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        channels, received = asyncio.run(_watch(port, time.monotonic() + 200))
    finally:
        stdout, stderr = finish(proc, 200)
    # the live view is what is tested here: a starved realtime run may also end in a fallback,
    # a watchdog trip or recorded samples lost (8, 16, 32), and its exit status says so
    starved = 8 | 16 | 32
    ok = proc.returncode == 0 or (mode == "realtime" and proc.returncode & ~starved == 0)
    assert ok, stderr[-2000:]
    assert f"Foxglove live view on ws://127.0.0.1:{port}" in stderr
    expected = set(contract.TOPIC_TYPES) | ({contract.CLOCK_TOPIC} if mode == "lockstep" else set())
    assert set(channels) == expected
    for topic, channel in channels.items():
        assert channel["encoding"] == "cdr" and channel["schemaEncoding"] == "ros2msg"
        assert channel["schemaName"] == (contract.TOPIC_TYPES.get(topic) or contract.CLOCK)
    assert "float64 data" in channels[contract.ANGLE]["schema"]
    bag = read_bag(out)
    for topic in WANTED:
        got = received[topic]
        assert len(got) > 100, (topic, len(got))
        data = bag.topics[topic]
        if mode == "lockstep":  # each live sample is the bag's of its log time
            assert data.count == 3000  # and the bag lost nothing
            # a client too slow for a run at several x real time loses live messages (the
            # SDK's per-client backlog; etv_bag.live), never recorded ones
            times = np.array([t for t, _ in got], dtype=np.int64)
            at = np.searchsorted(data.log_time, times)
            assert (at < data.count).all(), topic
            np.testing.assert_array_equal(data.log_time[at], times, topic)
            np.testing.assert_array_equal(data.values[at], [v for _, v in got], topic)
        else:
            assert {v for _, v in got} <= set(data.values.tolist()), topic
        times = np.array([t for t, _ in got])
        assert (np.diff(times) > 0).all() if mode == "lockstep" else (np.diff(times) >= 0).all()


def test_bad_address_is_one_line(tmp_path, capsys):
    from etv_bringup.run import main

    assert main(["--foxglove", "nohost:x", "--out", str(tmp_path / "x"), "--quiet"]) == 2
    err = capsys.readouterr().err.strip().splitlines()[-1]
    assert err == "etv-run: error: --foxglove expects [HOST:]PORT, got 'nohost:x'"


def test_address_parsing():
    assert parse_address("8765") == ("127.0.0.1", 8765)  # loopback unless a host is named
    assert parse_address("0.0.0.0:9000") == ("0.0.0.0", 9000)
    assert parse_address("[::1]:8765") == ("::1", 8765)
    for bad in ("x", "host:", ":80", "70000", "-1"):
        with pytest.raises(LiveError):
            parse_address(bad)
