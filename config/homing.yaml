# Parameters of the `homing` node (ros2 run anglenav_ros homing --ros-args
# --params-file <share>/config/homing.yaml).  Defaults: the paper's B21R base
# (Sec. V: at most 0.30 m/s and 0.1 rad/s).  Angles in radians, times in seconds.
/homing:
  ros__parameters:
    # Commands
    rate: 10.0                 # cmd_vel rate, Hz (the B21 driver loop runs at 10 Hz)
    stamped: false             # true: geometry_msgs/TwistStamped (Jazzy diff_drive_controller)
    frame_id: base_link        # header.frame_id of TwistStamped
    stop_hold: 2.0             # zero commands keep coming this long after a stop
    holonomic: false           # true: omnidirectional base, linear.x and linear.y
    # Base limits (B21R) and shaping gains; all changeable at run time
    max_linear: 0.30           # m/s
    max_angular: 0.1           # rad/s
    max_linear_accel: 0.3      # m/s^2
    max_angular_accel: 0.3     # rad/s^2
    k_linear: 3.0              # m/s per rad of the largest |Delta theta| (code default 1.0;
                               # 3 takes a third off the time to B and E, still stable)
    k_angular: 1.0             # rad/s per rad of heading error toward M
    align_angle: 0.35          # rad: beyond this heading error, turn in place
    # Safety
    bearings_timeout: 0.5      # older bearings stop the base (state lost)
    use_header_stamp: true     # age bearings by header stamp as well as arrival
    min_confidence: 0.0        # JointState effort under this = landmark unseen
    # Solid landmarks (read at start_homing): bend M around landmarks that look wide
    # (JointState velocity = apparent width, rad) and carry one landmark hidden behind
    # a nearer, wider one at its bearing; false: any missing landmark stops the base
    solid_landmarks: true
    # Range guard on topic scan (sensor_msgs/LaserScan, angles in the base frame)
    scan_timeout: 0.5          # older scans are ignored
    clearance_start_range: 0.76  # m: nearer returns start bending M (0.26 m radius + 0.5)
    clearance_full_range: 0.38   # m: here M keeps nothing toward the return
    clearance_sectors: 24      # scan reduced to the nearest return per sector
    require_scan: false        # true: no fresh scan stops the base (state lost)
    # Goal test (read at start_homing): every |Delta theta| under goal_tolerance
    # for reached_count bearings messages in a row
    goal_tolerance: 0.0005235987755982988   # 0.03 deg (code default 0.3 deg: 3-6 cm
                                            # off with the real tracker; 0.05 deg left
                                            # F at 0.94 cm, this 0.6 cm)
    reached_count: 3
    # Snapshots
    landmark_ids: [L1, L2, L3] # order fixes the pairs (L1-L2, L2-L3, L3-L1); ['*'] = any seen
    snapshot_dir: ""           # "" = $ROS_HOME/anglenav_ros/snapshots (~/.ros/...)
    snapshot_name: snapshot    # name capture_snapshot stores under
    overwrite_snapshots: false
    goal: ""                   # start_homing target; "" = last captured (or newest stored)
    capture_window: 0.5        # capture averages the bearings of the last 0.5 s
    capture_max_spread: 0.2    # refuse a capture whose bearings varied more (rad)
    # Routes (anglenav_ros/nodes/route_services.py, docs/routes.md): services
    # start_teaching, add_milestone, stop_teaching, start_route; topic route_progress.
    # Routes are stored in <snapshot_dir>/routes/<route_name>.yaml (landmark_ids: give
    # every landmark of the building, or ['*'])
    route_name: route
    route_direction: reverse   # reverse: back to where teaching started; forward
    route_pass_tolerance: 0.05235987755982989   # 3 deg: intermediate milestones pass
