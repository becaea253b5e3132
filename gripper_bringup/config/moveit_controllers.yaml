# MoveIt 2 controller configuration for the gripper suite (moveit_simple_controller_manager):
# load it into move_group with the robot's other controllers, e.g. in a moveit_configs_utils
# launch: MoveItConfigsBuilder(...).trajectory_execution(file_path='config/moveit_controllers.yaml').
#
# The controller's name is the suite's namespace and action_ns its action, so MoveIt sends
# control_msgs/action/GripperCommand goals to /gripper/gripper_cmd (move_group in the root
# namespace): command.position = the opening in m, command.max_effort = the force limit in N
# (0 = the controller's max_force_n, above it the goal is rejected). The joint is the
# controller's joint_name, the prismatic joint gripper_opening of gripper_description's URDF
# (with prefix:=left_ it is left_gripper_opening). Result: reached_goal or stalled (an object
# held at max_effort), as MoveIt's GripperCommand handle expects.
moveit_controller_manager: moveit_simple_controller_manager/MoveItSimpleControllerManager

moveit_simple_controller_manager:
  controller_names:
    - gripper
  gripper:
    type: GripperCommand
    action_ns: gripper_cmd
    default: true
    joints:
      - gripper_opening
    max_effort: 12.0        # N: the report's MEDIUM level
    allow_failure: false    # an ABORTED goal (preempted, FAULT) fails the execution; the
                            # suite ends a grasp that stalls on the object SUCCEEDED anyway

# Two grippers (two_grippers.launch.py: /left with prefix left_, /right with right_):
#
# moveit_simple_controller_manager:
#   controller_names: [left, right]
#   left:
#     type: GripperCommand
#     action_ns: gripper_cmd
#     default: true
#     joints: [left_gripper_opening]
#     max_effort: 12.0
#   right:
#     type: GripperCommand
#     action_ns: gripper_cmd
#     default: true
#     joints: [right_gripper_opening]
#     max_effort: 12.0
