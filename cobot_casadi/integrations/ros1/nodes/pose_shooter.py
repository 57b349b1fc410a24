#!/usr/bin/python3
# A ROS 1 node run by Debian's Python 3 (rospy), not by the package: see ../rviz.py.
"""Publish each pose on /joint_states (and the path as markers), let RViz draw it, take a screenshot."""
import json, subprocess, sys, time
import rospy
from geometry_msgs.msg import Point
from sensor_msgs.msg import JointState
from std_msgs.msg import ColorRGBA
from visualization_msgs.msg import Marker, MarkerArray

spec = json.load(open(sys.argv[1]))
rospy.init_node("cobot_casadi_rviz_poses", disable_signals=True)
js_pub = rospy.Publisher("/joint_states", JointState, queue_size=10)
mk_pub = rospy.Publisher(spec["marker_topic"], MarkerArray, queue_size=1, latch=True)
t0 = time.monotonic()
while mk_pub.get_num_connections() < 1 or js_pub.get_num_connections() < 1:
    if time.monotonic() - t0 > spec["timeout"]:
        sys.exit("RViz or robot_state_publisher did not subscribe within %g s" % spec["timeout"])
    time.sleep(0.05)
print("subscribed %.2f" % (time.monotonic() - t0), flush=True)

def marker(mid, kind, rgba, scale):
    m = Marker()
    m.header.frame_id = spec["frame"]
    m.ns, m.id, m.type, m.action = "cobot_casadi", mid, kind, Marker.ADD
    m.pose.orientation.w = 1.0
    m.scale.x = m.scale.y = m.scale.z = scale
    m.color = ColorRGBA(*rgba)
    return m

def markers(k):
    path = marker(0, Marker.LINE_STRIP, (0.95, 0.45, 0.1, 1.0), spec["line_width"])
    path.points = [Point(*p) for p in spec["path_points"]]
    shots = marker(1, Marker.SPHERE_LIST, (0.1, 0.1, 0.1, 1.0), 2.5 * spec["line_width"])
    shots.points = [Point(*p) for p in spec["pose_points"][: k + 1]]
    title = marker(2, Marker.TEXT_VIEW_FACING, (0.0, 0.0, 0.0, 1.0), spec["text_height"])
    title.pose.position = Point(*spec["text_point"])
    title.text = spec["title"]
    out = [path, shots, title]
    for j in range(k + 1):  # the time of every pose so far, next to its tool point
        label = marker(3 + j, Marker.TEXT_VIEW_FACING, (0.1, 0.1, 0.1, 1.0), 0.7 * spec["text_height"])
        x, y, z = spec["pose_points"][j]
        label.pose.position = Point(x, y, z - spec["label_lift"])
        label.text = spec["labels"][j]
        out.append(label)
    return MarkerArray(markers=out)

for k, (q, png) in enumerate(zip(spec["poses"], spec["pngs"])):
    mk_pub.publish(markers(k))
    t_end = time.monotonic() + (spec["warmup"] if k == 0 else 0.0) + spec["settle"]
    while time.monotonic() < t_end:
        msg = JointState()
        msg.header.stamp = rospy.Time.now()
        msg.name, msg.position = spec["names"], q
        js_pub.publish(msg)
        time.sleep(0.05)
    subprocess.run([spec["import"], "-display", spec["display"], "-window", "root", png], check=True)
    print("shot %d %.2f" % (k, time.monotonic() - t0), flush=True)
rospy.signal_shutdown("done")
