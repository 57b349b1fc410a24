#!/usr/bin/python3
# A ROS 1 node run by Debian's Python 3 (rospy), not by the package: see ../roundtrip.py.
"""Record /tf, /tf_static and /joint_states until every expected stamp has its /tf (or quiet)."""
import json, os, sys, threading, time
import rospy
from sensor_msgs.msg import JointState
from tf2_msgs.msg import TFMessage

out, ready_file, played_file, expected, quiet, timeout = sys.argv[1], sys.argv[2], sys.argv[3], int(sys.argv[4]), float(sys.argv[5]), float(sys.argv[6])
lock = threading.Lock()
tf, tf_static, js = [], [], []
tf_stamps = set()
last = [time.monotonic()]

def rows(msg):
    return [[tr.header.stamp.secs, tr.header.stamp.nsecs, tr.header.frame_id, tr.child_frame_id,
             tr.transform.translation.x, tr.transform.translation.y, tr.transform.translation.z,
             tr.transform.rotation.x, tr.transform.rotation.y, tr.transform.rotation.z, tr.transform.rotation.w]
            for tr in msg.transforms]

def on_tf(msg, static):
    r = rows(msg)
    with lock:
        (tf_static if static else tf).append(r)
        if not static:
            tf_stamps.update((x[0], x[1]) for x in r)
        last[0] = time.monotonic()

def on_js(msg):
    with lock:
        js.append([msg.header.stamp.secs, msg.header.stamp.nsecs, list(msg.name), list(msg.position)])
        last[0] = time.monotonic()

rospy.init_node("cobot_casadi_tf_reader", anonymous=True, disable_signals=True)
sub_tf = rospy.Subscriber("/tf", TFMessage, on_tf, callback_args=False, queue_size=None, tcp_nodelay=True)
sub_static = rospy.Subscriber("/tf_static", TFMessage, on_tf, callback_args=True, queue_size=None)
sub_js = rospy.Subscriber("/joint_states", JointState, on_js, queue_size=None, tcp_nodelay=True)
t0 = time.monotonic()
while not (tf_static and sub_tf.get_num_connections() > 0):
    if time.monotonic() - t0 > timeout:
        sys.exit("no /tf_static or /tf publisher within %g s" % timeout)
    time.sleep(0.01)
open(ready_file, "w").close()
while True:
    time.sleep(0.01)
    with lock:
        done = len(tf_stamps) >= expected and len(js) >= expected
        idle = time.monotonic() - last[0]
    if done or (os.path.exists(played_file) and idle > quiet) or time.monotonic() - t0 > timeout:
        break
with lock:
    json.dump({"tf": tf, "tf_static": tf_static, "joint_states": js}, open(out + ".tmp", "w"))
os.replace(out + ".tmp", out)
rospy.signal_shutdown("done")
