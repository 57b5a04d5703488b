"""The workspace client (test_colcon_workspace.py runs it with the workspace's environment
sourced): the calls a ROS user makes with the ros2 CLI, as rclpy calls; prints one JSON line.

    python workspace_client.py NAMESPACE
"""

import json
import re
import sys
import time

import rclpy
from rclpy.action import ActionClient
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

import mep_msgs
from mep_msgs.action import ExecuteSkill
from mep_msgs.msg import RecorderStatus, Reply
from mep_msgs.srv import ListSkills, Reset, Train

ns = sys.argv[1]
rclpy.init()
node = rclpy.create_node("workspace_client")

clients = {}


def call(srv, name, req, timeout=120):
    c = clients.get(name) or clients.setdefault(name, node.create_client(srv, f"{ns}/{name}"))
    assert c.wait_for_service(timeout_sec=60), f"{ns}/{name} is not served"
    fut = c.call_async(req)
    rclpy.spin_until_future_complete(node, fut, timeout_sec=timeout)
    assert fut.done(), f"{name} did not answer within {timeout} s"
    return fut.result()


out = {}
# ready: the skill server answers list with OK once it has the world's description
# (ros2 service call ... list)
deadline = time.monotonic() + 120
while (code := call(ListSkills, "skill_server/list", ListSkills.Request()).reply.code) != Reply.OK:
    assert code == Reply.NO_WORLD and time.monotonic() < deadline, f"skill_server/list: code {code}"
    rclpy.spin_once(node, timeout_sec=0.2)
# the venv's recorder records what comes after it subscribed (volatile topics, as rosbag2):
# wait for it
status = []
node.create_subscription(
    RecorderStatus,
    f"{ns}/recorder/status",
    status.append,
    QoSProfile(
        depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL
    ),
)
want = {
    f"{ns}/world/transitions",
    f"{ns}/skill_server/library",
    f"{ns}/world/act/_service_event",
    f"{ns}/skill_server/train/_service_event",
}
deadline = time.monotonic() + 120
while not (status and want <= set(status[-1].topics)):
    assert time.monotonic() < deadline, f"the recorder does not record {sorted(want)}"
    rclpy.spin_once(node, timeout_sec=0.2)
# ros2 service call {ns}/world/reset mep_msgs/srv/Reset "{}"
out["reset"] = call(Reset, "world/reset", Reset.Request()).reply.code
# ros2 service call {ns}/skill_server/train mep_msgs/srv/Train "{steps: 300}"
r = call(Train, "skill_server/train", Train.Request(steps=300), timeout=300)
out["train"], out["trained"] = r.reply.code, r.report.steps
# ros2 service call {ns}/skill_server/list mep_msgs/srv/ListSkills "{}"
out["skills"] = list(call(ListSkills, "skill_server/list", ListSkills.Request()).list.skills)
call(Reset, "world/reset", Reset.Request())
# ros2 action send_goal --feedback {ns}/skill_server/execute_skill
#   mep_msgs/action/ExecuteSkill "{skill: wood_to_1, budget: 30}"
ac = ActionClient(node, ExecuteSkill, f"{ns}/skill_server/execute_skill")
assert ac.wait_for_server(timeout_sec=60)
feedback = []
goal = ExecuteSkill.Goal(skill="wood_to_1", budget=30)
gf = ac.send_goal_async(goal, feedback_callback=lambda m: feedback.append(m.feedback.steps_done))
rclpy.spin_until_future_complete(node, gf, timeout_sec=60)
handle = gf.result()
rf = handle.get_result_async()
rclpy.spin_until_future_complete(node, rf, timeout_sec=120)
res = rf.result().result.result
out.update(
    accepted=handle.accepted,
    status=rf.result().status,
    feedback=feedback,
    skill=res.skill,
    steps=res.steps,
    budget=res.budget,
    success=res.success,
    code=res.reply.code,
)
out["module"] = mep_msgs.__file__
maps = open("/proc/self/maps").read()
out["libs"] = sorted(set(re.findall(r"(/\S*libmep_msgs__\S+\.so)", maps)))
node.destroy_node()
rclpy.shutdown()
print(json.dumps(out))
