"""etv_ros.local_bus in a process of its own (Fast DDS reads the profile that makes a
process ignore its own endpoints once, at its first participant): local delivery without
an executor, other participants still served through DDS, the command authority still
telling the owner's messages from a local intruder's, another process's messages on a
topic published here dropped and counted, a deferred publisher's DDS send
after its chain's, held sends at the release."""

from __future__ import annotations

import json
import os
import subprocess
import sys

from conftest import next_domain_id

from etv_core import contract
from etv_ros.local_bus import HEARTBEAT_PERIOD, LOOK_EVERY, PROFILE

SCRIPT = r"""
import json, sys, time
from struct import unpack_from
from etv_ros.env import prepare_ros_env
prepare_ros_env()
import rclpy
from rclpy.context import Context
from std_msgs.msg import Float64
from etv_core import contract
from etv_ros.authority import CommandAuthority
from etv_ros.entry import make_executor
from etv_ros.local_bus import LOOK_EVERY, LocalBus, ignoring_local_endpoints
from etv_ros.loop import Input, TickLoop
from etv_ros.message_info import with_info
from etv_ros.qos import topic_qos
from etv_ros.wire import publish_float

domain = int(sys.argv[1])
with ignoring_local_endpoints():
    ctx = Context()
    rclpy.init(context=ctx, domain_id=domain)
    bus = LocalBus.install(ctx)
out = {"bus": bus is not None}
topic = contract.relative(contract.VOLTAGE)
listener = rclpy.create_node("listener", context=ctx)
authority = CommandAuthority(listener, contract.VOLTAGE)
loop = TickLoop(listener, lambda t, v: None, [Input(contract.VOLTAGE, gate=authority.accept)],
                0.001, lockstep=False)
talker = rclpy.create_node("talker", context=ctx)
pub = talker.create_publisher(Float64, topic, topic_qos())
bus.attach(pub)
for i in range(5):
    publish_float(pub, float(i))
out["local_received"] = loop.received[contract.VOLTAGE]  # no executor has spun
out["local_latest"] = loop._latest[contract.VOLTAGE]
out["local_matched"] = pub.get_subscription_count()  # the listener is not a DDS match

other = Context()  # another participant: what another process would be
rclpy.init(context=other, domain_id=domain)
remote = rclpy.create_node("remote", context=other)
got = []
remote.create_subscription(Float64, topic, lambda m: got.append(m.data), topic_qos())
executor = make_executor(other)
executor.add_node(remote)
end = time.monotonic() + 10
while pub.get_subscription_count() < 1 and time.monotonic() < end:
    executor.spin_once(timeout_sec=0.01)
for i in range(300):
    publish_float(pub, 100.0 + i)
end = time.monotonic() + 10
while (not got or got[-1] != 399.0) and time.monotonic() < end:
    executor.spin_once(timeout_sec=0.01)
out["remote_received"] = len(got)
out["remote_last"] = got[-1] if got else None
out["remote_first"] = got[0] if got else None

# a deferred publisher: its DDS send follows the sends of the chain it started
estimate = contract.relative(contract.ESTIMATE_ANGLE)
stamps = {"urgent": [], "deferred": []}
def stamp(kind):  # raw: (CDR bytes, message info)
    return with_info(
        lambda d, info: stamps[kind].append((info["source_timestamp"], unpack_from("<d", d, 4)[0]))
    )
watcher = rclpy.create_node("watcher", context=other)
watcher.create_subscription(Float64, topic, stamp("urgent"), topic_qos(), raw=True)
watcher.create_subscription(Float64, estimate, stamp("deferred"), topic_qos(), raw=True)
executor.add_node(watcher)
late = talker.create_publisher(Float64, estimate, topic_qos())
end = time.monotonic() + 10
while (late.get_subscription_count() < 1 or pub.get_subscription_count() < 2) and (
    time.monotonic() < end
):
    executor.spin_once(timeout_sec=0.01)
for _ in range(LOOK_EVERY):  # pub's next look sees the new reader
    publish_float(pub, 0.5)
bus.attach(late, defer=True)
bus.subscribe(late.topic_name, lambda data, info: publish_float(pub, 1000.0 + data[4]))
stamps["urgent"].clear()
for i in range(3):
    publish_float(late, float(i))
end = time.monotonic() + 10
while len(stamps["deferred"]) < 3 and time.monotonic() < end:
    executor.spin_once(timeout_sec=0.01)
end = time.monotonic() + 1
while time.monotonic() < end:
    executor.spin_once(timeout_sec=0.01)
urgent = [t for t, v in stamps["urgent"] if v >= 1000.0]
out["deferred_order"] = [
    [urgent[i] < t for i, (t, _) in enumerate(stamps["deferred"])],
    [t < urgent[i + 1] for i, (t, _) in enumerate(stamps["deferred"][:-1])],
    len(urgent),
]

# held (a realtime period of TimerDispatch): nothing goes to DDS before the release, then
# the others' sends, the deferred last
for kind in stamps:
    stamps[kind].clear()
bus.hold()
publish_float(late, 5.0)  # deferred; its local delivery publishes 1000 (+ its 1st byte) on pub
publish_float(pub, 2000.0)
held_local = loop._latest[contract.VOLTAGE]  # delivered in the process at once
released = time.time_ns()
bus.release()
end = time.monotonic() + 10
while (len(stamps["urgent"]) < 2 or not stamps["deferred"]) and time.monotonic() < end:
    executor.spin_once(timeout_sec=0.01)
out["held"] = [
    held_local,
    [v for _, v in stamps["urgent"]],
    [v for _, v in stamps["deferred"]],
    all(t >= released for t, _ in stamps["urgent"] + stamps["deferred"]),
    max(t for t, _ in stamps["urgent"]) <= min(t for t, _ in stamps["deferred"]),
]

intruder = rclpy.create_node("intruder", context=ctx)
bad = intruder.create_publisher(Float64, topic, topic_qos())
bus.attach(bad)
before = loop.received[contract.VOLTAGE]
for i in range(3):
    publish_float(bad, -1.0)
publish_float(pub, 7.0)
out["after_intruder"] = loop.received[contract.VOLTAGE] - before
out["rejected"] = authority.rejected
out["latest"] = loop._latest[contract.VOLTAGE]

# another process's messages on a topic a publisher here publishes: dropped and counted
here = make_executor(ctx)
here.add_node(listener)
foreign = remote.create_publisher(Float64, topic, topic_qos())
end = time.monotonic() + 10
while foreign.get_subscription_count() < 1 and time.monotonic() < end:
    executor.spin_once(timeout_sec=0.01)
    here.spin_once(timeout_sec=0.01)
before = loop.received[contract.VOLTAGE]
for i in range(4):
    publish_float(foreign, -5.0)
resolved = listener.resolve_topic_name(topic)
end = time.monotonic() + 10
while bus.foreign.get(resolved, 0) < 4 and time.monotonic() < end:
    here.spin_once(timeout_sec=0.01)
out["foreign"] = [bus.foreign.get(resolved, 0), loop.received[contract.VOLTAGE] - before,
                  authority.rejected, loop._latest[contract.VOLTAGE]]
print(json.dumps(out))
here.shutdown()
executor.shutdown()
for n in (listener, talker, intruder, remote, watcher):
    n.destroy_node()
rclpy.try_shutdown(context=ctx)
rclpy.try_shutdown(context=other)
"""


def test_local_bus_delivers_in_process_and_keeps_dds_and_the_authority(tmp_path):
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    env.pop("FASTRTPS_DEFAULT_PROFILES_FILE", None)
    proc = subprocess.run(
        [sys.executable, "-c", SCRIPT, str(next_domain_id())],
        env=env,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 0, proc.stderr[-2000:]
    out = json.loads(proc.stdout.strip().splitlines()[-1])
    assert out["bus"]
    assert out["local_received"] == 5 and out["local_latest"] == 4.0  # inline, no executor
    assert out["local_matched"] == 0  # the local reader is not a DDS match: no duplicates
    # DDS still serves another participant: from the first look after it matched (at most
    # LOOK_EVERY publishes late) every message, in order
    assert out["remote_last"] == 399.0 and out["remote_first"] <= 100.0 + LOOK_EVERY
    assert out["remote_received"] == 400 - out["remote_first"]
    # a deferred publish goes to DDS after the publish its local delivery made, before
    # the next chain's
    assert out["deferred_order"] == [[True] * 3, [True] * 2, 3]
    # held sends leave at the release only, the deferred one last; local delivery is inline
    assert out["held"] == [2000.0, [1000.0, 2000.0], [5.0], True, True]
    assert out["after_intruder"] == 1 and out["rejected"] == 3  # the intruder's dropped
    assert out["latest"] == 7.0  # the owner's command followed
    # another process on a topic published here (another run): dropped before the tick loop
    # and the authority, counted for the domain guard
    assert out["foreign"] == [4, 0, 3, 7.0]


def test_the_profile_sets_the_heartbeat_and_ignores_local_endpoints():
    """The bus's profiles file: the participants ignore their own endpoints, and the
    writers heartbeat often enough that a loop-rate writer has a small part of its history
    to drop per acknowledgement (a pass over a thousand samples stalled a process for
    milliseconds once a second)."""
    import xml.etree.ElementTree as ET

    ns = {"f": "http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles"}
    root = ET.fromstring(PROFILE)
    names = [e.text for e in root.iterfind(".//f:participant//f:property/f:name", ns)]
    assert names == ["fastdds.ignore_local_endpoints"]
    period = root.find(".//f:data_writer/f:times/f:heartbeatPeriod", ns)
    assert period is not None
    sec, nsec = (int(period.findtext(f"f:{k}", "", ns)) for k in ("sec", "nanosec"))
    assert sec + nsec * 1e-9 == HEARTBEAT_PERIOD
    assert HEARTBEAT_PERIOD * contract.LOOP_RATE_HZ <= contract.QOS.depth / 10
