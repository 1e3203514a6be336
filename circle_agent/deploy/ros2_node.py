"""A ROS 2 node that drives a TurtleBot3 with an exported policy.

It subscribes to ``/odom`` (``nav_msgs/Odometry``) and publishes ``/cmd_vel``
(``geometry_msgs/Twist``) every control period of the export's contract, as TurtleBot3's
bringup expects; a stale pose or a shutdown publishes a zero twist. The logic is
:class:`~circle_agent.deploy.controller.CommandLoop`'s; this module only wires it to ROS.
``rclpy`` and the message packages come with a ROS 2 install and are imported when the
node starts, so the module imports without them::

    python -m circle_agent.deploy.ros2_node --ros-args -p export_dir:=/path/to/export \\
        -p radius:=3.0 -p center_x:=0.0 -p center_y:=0.0

Parameters: ``export_dir`` (required), ``radius``, ``center_x``, ``center_y`` (the commanded
circle in the odometry frame; default: the contract's), ``stale_after_s`` (0.5),
``odom_topic`` (``/odom``), ``cmd_vel_topic`` (``/cmd_vel``).
"""

from __future__ import annotations

import sys

from circle_agent.deploy.controller import CircleController, CommandLoop, yaw_of_quaternion


def main(argv: list[str] | None = None) -> int:
    try:
        import rclpy
        from geometry_msgs.msg import Twist
        from nav_msgs.msg import Odometry
        from rclpy.node import Node
    except ImportError:
        needs = "rclpy, nav_msgs, geometry_msgs"
        print(f"error: ros2_node needs a ROS 2 install ({needs})", file=sys.stderr)
        return 2

    class CircleNode(Node):
        def __init__(self) -> None:
            super().__init__("circle_agent")
            export_dir = self.declare_parameter("export_dir", "").value
            if not export_dir:
                raise ValueError("parameter export_dir: required (an export dir)")
            controller = CircleController.from_export(export_dir)
            circle = controller.contract["circle"]
            radius = self.declare_parameter("radius", circle["radius"]).value
            cx = self.declare_parameter("center_x", circle["center"][0]).value
            cy = self.declare_parameter("center_y", circle["center"][1]).value
            controller.command_circle(radius, (cx, cy))
            stale = self.declare_parameter("stale_after_s", 0.5).value
            self.loop = CommandLoop(controller, stale)
            odom = self.declare_parameter("odom_topic", "/odom").value
            cmd_vel = self.declare_parameter("cmd_vel_topic", "/cmd_vel").value
            self.publisher = self.create_publisher(Twist, cmd_vel, 10)
            self.create_subscription(Odometry, odom, self.on_odometry, 10)
            self.create_timer(controller.control_period_s, self.on_tick)

        def now_s(self) -> float:
            return self.get_clock().now().nanoseconds * 1e-9

        def on_odometry(self, message) -> None:
            pose = message.pose.pose
            q = pose.orientation
            stamp = message.header.stamp.sec + message.header.stamp.nanosec * 1e-9
            yaw = yaw_of_quaternion(q.x, q.y, q.z, q.w)
            self.loop.pose(pose.position.x, pose.position.y, yaw, stamp)

        def on_tick(self) -> None:
            self.publish(*self.loop.command(self.now_s()))

        def publish(self, v: float, omega: float) -> None:
            twist = Twist()
            twist.linear.x, twist.angular.z = float(v), float(omega)
            self.publisher.publish(twist)

    rclpy.init(args=argv)
    node = CircleNode()
    try:
        rclpy.spin(node)
    except KeyboardInterrupt:
        pass
    finally:
        node.publish(0.0, 0.0)  # stop the robot
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
