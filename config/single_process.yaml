# single_process: controller + mru_driver + winch_sensor_driver + servo_driver in one
# process. Every node first reads its own config/<node>.yaml; this file comes after
# them and overrides. `/**` applies to every node of the process (the controller
# declares none of the bus parameters, so it ignores them).
/**:
  ros__parameters:
    can_interface: remote
    can_channel: ws://127.0.0.1:54001/
servo_driver:
  ros__parameters:
    # the controller's commands reach the servo driver by a direct call in this process
    # (the ServoCommand is still published on /hcs/servo/command for everyone else)
    in_process_commands: true
