"""``ros2 run trajectory_server server``: setpoint trajectories over ROS 2.

Services ``~/generate`` (GenerateTrajectory: one move from a start position),
``~/generate_sequence`` (GenerateSequence: moves with dwells) and ``~/get_set``
(GetTrajectorySet: the tasks of the class); every trajectory handed out is also
published on ``~/setpoints`` (Trajectory). x and y stay inside the plant's stroke (the
``stroke`` of the plant file ``mmpa_config``, the file the sims read). The node only
turns requests into calls of ``generate_sequence`` and the class.
"""
from __future__ import annotations

from rclpy.node import Node
from rclpy.qos import QoSDurabilityPolicy, QoSProfile, QoSReliabilityPolicy

from mmpa_model.parameters import load_parameters
from tail_ilc_common.conversions import profile_from_msg, profile_to_msg, trajectory_to_msg
from tail_ilc_common.diagnostics import OK, Health, NodeDiagnostics
from tail_ilc_common.guards import guarded_service
from tail_ilc_common.node_main import run_node
from tail_ilc_common.params import declare_parameters, specs_from
from tail_ilc_core.trajectory import AXES
from tail_ilc_msgs.msg import Trajectory as TrajectoryMsg
from tail_ilc_msgs.srv import GenerateSequence, GenerateTrajectory, GetTrajectorySet
from trajectory_server.fourth_order import ProfileError
from trajectory_server.generate import generate_sequence
from trajectory_server.server_settings import ServerSettings
from trajectory_server.trajectory_class import class_file, load_class

PARAMS = specs_from(ServerSettings)  # config/server.yaml: generated from them


class TrajectoryServer(Node):
    def __init__(self) -> None:
        super().__init__("trajectory_server")
        params = declare_parameters(self, "trajectory_server", "server.yaml", PARAMS)
        self.stroke = load_parameters(params["mmpa_config"] or None).stroke
        self.trajectory_class = load_class(params["class_config"]
                                           or class_file("planar_class.yaml"), self.stroke)
        qos = QoSProfile(depth=params["setpoints_depth"],
                         reliability=QoSReliabilityPolicy.RELIABLE,
                         durability=QoSDurabilityPolicy.VOLATILE)
        self.setpoints = self.create_publisher(TrajectoryMsg, "~/setpoints", qos)
        self.create_service(GenerateTrajectory, "~/generate", self.on_generate)
        self.create_service(GenerateSequence, "~/generate_sequence", self.on_generate_sequence)
        self.create_service(GetTrajectorySet, "~/get_set", self.on_get_set)
        self.answered = {"ok": 0, "refused": 0}
        NodeDiagnostics(self, lambda: Health(OK, f"{self.answered['ok']} answered, "
                                             f"{self.answered['refused']} refused",
                                             {**self.answered,
                                              "class": self.trajectory_class.source}))
        sizes = ", ".join(f"{name} {len(self.trajectory_class.members(name))}"
                          for name in self.trajectory_class.set_names)
        self.get_logger().info(f"trajectory class {self.trajectory_class.source}: {sizes}; serving")

    def param(self, name: str):
        return self.get_parameter(name).value

    def publish(self, msg: TrajectoryMsg) -> None:
        if self.param("publish_setpoints"):
            self.setpoints.publish(msg)

    @guarded_service
    def on_generate(self, request, response):
        return self.generated(response, [request.profile], [], request, "profile")

    @guarded_service
    def on_generate_sequence(self, request, response):
        return self.generated(response, list(request.moves), list(request.dwell_times),
                              request, None)

    def generated(self, response, moves, dwell_times, request, name):
        """Answer a generate request: the trajectory, or success=false and why."""
        axis = request.axis or "x"
        try:
            traj = generate_sequence(
                [profile_from_msg(m) for m in moves], dwell_times, axis=axis,
                duration=request.duration,
                sample_time=request.sample_time or self.param("default_sample_time"),
                start_time=request.start_time, start_position=request.start_position,
                settling_time=self.param("settling_time"), max_samples=self.param("max_samples"),
                min_scan_window=self.param("min_scan_window"), stroke=self.stroke.range(axis),
                trajectory_id=f"gen-{self.get_clock().now().nanoseconds:x}",
                names=(name,) if name else None)
        except ProfileError as exc:
            response.success, response.message = False, str(exc)
            self.answered["refused"] += 1
            self.get_logger().warning(f"generate refused: {exc}")
            return response
        self.answered["ok"] += 1
        response.trajectory = trajectory_to_msg(traj, self.get_clock().now().to_msg())
        response.success = True
        response.message = "; ".join(["ok", *traj.notes])
        self.publish(response.trajectory)
        return response

    @guarded_service
    def on_get_set(self, request, response):
        if request.axis and request.axis not in AXES:
            response.success = False
            response.message = f"axis: {request.axis!r} is not one of {' '.join(AXES)}"
            return response
        try:
            members = self.trajectory_class.members(request.name)
        except KeyError as exc:
            response.success, response.message = False, f"name: {exc.args[0]}"
            return response
        response.total = len(members)
        if request.offset >= len(members):
            response.success = False
            response.message = (f"offset {request.offset} is past the end of set "
                                f"{request.name!r} (total {len(members)})")
            return response
        count = request.count or len(members) - request.offset
        cap = self.param("max_signals_per_request")
        if request.with_signals and count > cap:
            response.success = False
            response.message = (f"count {count} exceeds max_signals_per_request {cap} when "
                                "with_signals is true; page with offset/count")
            return response
        page = members[request.offset:request.offset + count]
        response.ids = [m.id for m in page]
        response.profiles = [profile_to_msg(m.profile) for m in page]
        if request.with_signals:
            stamp = self.get_clock().now().to_msg()
            response.trajectories = [
                trajectory_to_msg(traj, stamp) for m in page
                for traj in self.trajectory_class.task(m, request.axis or None)]
            for msg in response.trajectories:
                self.publish(msg)
        response.success, response.message = True, "ok"
        return response


def main(args=None) -> int:
    return run_node("trajectory_server", TrajectoryServer, startup_errors=(ProfileError,),
                    args=args)


if __name__ == "__main__":
    raise SystemExit(main())
