"""The recorder tests' own ROS node (``Peer``): a typed publisher of every mep topic and of robot
topics, an introspected ``world/act`` service with a client, an ``execute_skill`` action server with
a client, and the recorder's status as it comes."""

from __future__ import annotations

import rclpy

from ..conftest import wait_until


class Peer:
    """The test's own ROS node: typed publishers, an introspected service and an action server with
    a client."""

    def __init__(self, domain: int, ns: str, robot: str) -> None:
        from rclpy.action import ActionClient, ActionServer
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.service_introspection import ServiceIntrospectionState
        from std_msgs.msg import Float32, Int32, String

        from mep_msgs.action import ExecuteSkill
        from mep_msgs.msg import (
            Feedback,
            GoalResult,
            LibrarySnapshot,
            RecorderStatus,
            SkillEvent,
            State,
            Transition,
            WorldDescription,
        )
        from mep_msgs.srv import Act
        from mep_msgs_py.qos import EVENTS, LATCHED, LOSSLESS, SERVICE_EVENTS

        self.ctx = rclpy.Context()
        rclpy.init(context=self.ctx, domain_id=domain)
        self.node = rclpy.create_node("bag_test_peer", context=self.ctx, use_global_arguments=False)
        self.ex = SingleThreadedExecutor(context=self.ctx)
        self.ex.add_node(self.node)
        n = self.node
        self.pubs = {
            "world/description": n.create_publisher(
                WorldDescription, f"{ns}/world/description", LATCHED
            ),
            "world/state": n.create_publisher(State, f"{ns}/world/state", LATCHED),
            "world/transitions": n.create_publisher(
                Transition, f"{ns}/world/transitions", LOSSLESS
            ),
            "skill_server/events": n.create_publisher(
                SkillEvent, f"{ns}/skill_server/events", EVENTS
            ),
            "skill_server/library": n.create_publisher(
                LibrarySnapshot, f"{ns}/skill_server/library", LATCHED
            ),
            "skill_server/feedback": n.create_publisher(
                Feedback, f"{ns}/skill_server/feedback", EVENTS
            ),
            "goal_executor/result": n.create_publisher(
                GoalResult, f"{ns}/goal_executor/result", EVENTS
            ),
            f"{robot}/battery": n.create_publisher(Float32, f"{robot}/battery", 10),
            f"{robot}/odom_count": n.create_publisher(Int32, f"{robot}/odom_count", 10),
            f"{robot}/ignored": n.create_publisher(String, f"{robot}/ignored", 10),
        }
        self.status: list[RecorderStatus] = []
        n.create_subscription(RecorderStatus, f"{ns}/recorder/status", self.status.append, LATCHED)

        def act(req: Act.Request, res: Act.Response) -> Act.Response:
            res.reply.code = 0
            res.reply.message = f"did {req.action}"
            res.transition.action = req.action
            res.transition.seq = 1000 + len(req.action)
            return res

        self.srv = n.create_service(Act, f"{ns}/world/act", act)
        self.srv.configure_introspection(
            n.get_clock(), SERVICE_EVENTS, ServiceIntrospectionState.CONTENTS
        )
        self.act_client = n.create_client(Act, f"{ns}/world/act")

        def execute(goal_handle):
            for k in range(1, 4):
                goal_handle.publish_feedback(
                    ExecuteSkill.Feedback(
                        steps_done=k,
                        budget=goal_handle.request.budget,
                        action=f"a{k}",
                        element=f"a{k}",
                        arm=["a1", "a2", "a3"],
                        state=[k % 2 == 1, True],
                    )
                )
            goal_handle.succeed()
            res = ExecuteSkill.Result()
            res.result.skill = goal_handle.request.skill
            res.result.success = True
            res.result.steps = 3
            return res

        self.action_server = ActionServer(
            n, ExecuteSkill, f"{ns}/skill_server/execute_skill", execute
        )
        self.action_client = ActionClient(n, ExecuteSkill, f"{ns}/skill_server/execute_skill")

    def send_everything(self, iface, desc, transitions, robot: str) -> tuple[list, object]:
        """Publish the world's description, a state, ``transitions``, 3 skill events, a library
        snapshot (1 skill, 2 arms, 77 steps, 12 observations), 2 feedbacks, 2 goal results (ok;
        FAILED "budget spent"), 2 each of ``robot``'s battery, odom_count and ignored; call
        world/act 3 times (get_stone, get_wood, craft) and run one execute_skill goal (stone_to_1,
        budget 9: 3 feedbacks, succeeded). The skill events sent and the goal's handle."""
        from std_msgs.msg import Float32, Int32, String

        from mep_msgs.action import ExecuteSkill
        from mep_msgs.msg import Feedback, GoalResult, Reply
        from mep_msgs.srv import Act
        from mep_msgs_py.values import feature_values
        from mep_ros.ros.skill.messages import event_msg, snapshot_msg
        from mep_ros.ros.world.messages import state_msg

        p = self.pubs
        p["world/description"].publish(desc)
        p["world/state"].publish(state_msg(iface, 5, "s1", 0, 0, 0))
        for t in transitions:
            p["world/transitions"].publish(t)
        events = [
            event_msg(
                {"event": "arm_created", "skill": "stone_to_1", "arm": ["get_stone"], "n": 1},
                iface.features,
            ),
            event_msg(
                {
                    "event": "skill_executed",
                    "skill": "stone_to_1",
                    "arm": ["get_stone"],
                    "success": True,
                    "start_state": 0,
                },
                iface.features,
            ),
            event_msg(
                {
                    "event": "arm_selected",
                    "skill": "stone_to_1",
                    "arm": ["get_stone"],
                    "probability": 0.5,
                },
                iface.features,
            ),
        ]
        for e in events:
            p["skill_server/events"].publish(e)
        snap = {
            "world": iface.name,
            "totals": {"skills": 1, "arms": 2, "retired": 0, "steps": 77},
            "skills": [
                {
                    "skill": "stone_to_1",
                    "feature": iface.features[0],
                    "value": 1,
                    "attempts": 4,
                    "successes": 3,
                    "retired": 0,
                    "arms": [
                        {"arm": ["get_stone"], "n_s": 3, "n_t": 4, "length": 1, "initial": True},
                        {"arm": ["get_wood", "get_stone"], "n_s": 0, "n_t": 0, "length": 2},
                    ],
                }
            ],
        }
        p["skill_server/library"].publish(snapshot_msg(snap, 12))
        for k in range(2):
            p["skill_server/feedback"].publish(
                Feedback(source="skill_server", kind="train", done=k + 1, total=2)
            )
        goal = feature_values({iface.features[0]: 1})
        results = [
            GoalResult(
                reply=Reply(code=0, message="ok"),
                goal=goal,
                success=True,
                steps=7,
                budget=50,
                attempts=2,
                skills=["stone_to_1", "wood_to_1"],
                run=1,
            ),
            GoalResult(
                reply=Reply(code=Reply.FAILED, message="budget spent"),
                goal=goal,
                success=False,
                steps=50,
                budget=50,
                attempts=5,
                skills=["stone_to_1"],
                run=2,
            ),
        ]
        for r in results:
            p["goal_executor/result"].publish(r)
        for k in range(2):
            p[f"{robot}/battery"].publish(Float32(data=12.5 - k))
            p[f"{robot}/odom_count"].publish(Int32(data=100 + k))
            p[f"{robot}/ignored"].publish(String(data="not recorded"))
        for a in ("get_stone", "get_wood", "craft"):
            fut = self.act_client.call_async(Act.Request(action=a))
            self.spin_until(fut.done, 20, f"world/act {a}")
        assert self.action_client.wait_for_server(timeout_sec=10)
        gfut = self.action_client.send_goal_async(
            ExecuteSkill.Goal(skill="stone_to_1", budget=9, mode=1)
        )
        self.spin_until(gfut.done, 20, "goal accepted")
        handle = gfut.result()
        rfut = handle.get_result_async()
        self.spin_until(rfut.done, 20, "action result")
        assert rfut.result().result.result.success
        return events, handle

    def spin_until(self, cond, timeout: float, what: str):
        def step():
            self.ex.spin_once(timeout_sec=0.05)
            return cond()

        return wait_until(step, timeout, what, step=0.0)

    def close(self) -> None:
        self.action_client.destroy()
        self.action_server.destroy()
        self.ex.shutdown(timeout_sec=1.0)
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.ctx)
