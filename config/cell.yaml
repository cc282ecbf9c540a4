# The simulated many-eyed workcell (see docs/cell.md). Lengths in metres, angles in degrees.
# Timing numbers (Δs, Δq, Δc, Δf, deadlines, budgets) are not here: they are the topic
# contracts in qos/manyeyes_profiles.xml.

table_height_m: 0.0      # the belt the object rides on; the robot base stands on the same floor
demo_duration_s: 7.0

# Six simulated cameras on the cube frame around the cell (placement, focal length, principal
# point and radial distortion make the simulator's lens; the pipeline never reads them: it uses
# the calibration `manyeyes calibrate` measures; a real camera is listed by its id only) (the cell spans x -0.7..1.5, y -1.0..1.0,
# z 0..1.5; the frame stands 0.5 m beyond it horizontally and 1.0 m above it): four on the
# top edges, two on vertical edges at mid height, all aimed inward at the work area.
cameras:
  - {id: 0, position_m: [2.0, 0.0, 2.5],   look_at_m: [0.85, 0.0, 0.1], focal_px: 520, principal_point_px: [322.7, 237.4], distortion: [-0.090, 0.012, 0, 0, 0]}
  - {id: 1, position_m: [0.4, -1.5, 2.5],  look_at_m: [0.85, 0.0, 0.1], focal_px: 520, principal_point_px: [316.8, 241.1], distortion: [-0.085, 0.010, 0, 0, 0]}
  - {id: 2, position_m: [0.4, 1.5, 2.5],   look_at_m: [0.85, 0.0, 0.1], focal_px: 520, principal_point_px: [321.4, 242.5], distortion: [-0.095, 0.014, 0, 0, 0]}
  - {id: 3, position_m: [-1.2, 0.0, 2.5],  look_at_m: [0.85, 0.0, 0.1], focal_px: 520, principal_point_px: [318.1, 236.7], distortion: [-0.080, 0.009, 0, 0, 0]}
  - {id: 4, position_m: [2.0, -1.5, 1.25], look_at_m: [0.85, 0.0, 0.1], focal_px: 520, principal_point_px: [322.1, 241.7], distortion: [-0.100, 0.015, 0, 0, 0]}
  - {id: 5, position_m: [2.0, 1.5, 1.25],  look_at_m: [0.85, 0.0, 0.1], focal_px: 520, principal_point_px: [316.4, 238.3], distortion: [-0.088, 0.011, 0, 0, 0]}

# The seed's catch experiment: a 70 mm cylinder dragged in a straight line by a belt.
# motion: belt by default; accelerating (acceleration_m_s2) or fan (fan_sigma_m_s, fan_tau_s:
# blown about, an Ornstein-Uhlenbeck velocity), docs/capability.md.
objects:
  - {radius_m: 0.035, height_m: 0.06, start_m: [0.85, -0.30, 0.0], velocity_m_s: [0.0, 0.09, 0.0], brightness: 30}

render:
  noise_sigma: 2.0     # grey levels of Gaussian sensor noise
  gain_flicker: 0.01   # each frame's gain varies by this (standard deviation)
  seed: 1
  threads: 2           # the simulated camera array renders a set's cameras concurrently on these

robot:
  # tool pointing down, about 0.45 m above the belt
  home_joints_deg: [0, 20, 85, 0, 75, 0]
  alter_max_step_mm: 2.0     # d: 2 mm per Alter at Δc = 4 ms allows 500 mm/s (eq. 3.6)
  # motion_lag_ms: 140       # simulate another Δf than the alter_command contract promises
  # motion_lag_spread_ms: 30 # Δf over a 30 ms range about its mean (the seed saw 120-150 ms);
                             # default one 16 ms cycle (122-138 ms); at most two cycles
  # (the trajectory cycle is the joint_state contract's period, 16 ms as in chapter 2)
  max_tool_speed_m_s: 1.0    # the controller model's tool speed: d may be at most this per Δc
  # the robot's supervisor (docs/safety.md)
  stop_t_acc_ms: 100         # half of its smooth stop's blend (Paul's case 3)
  protective_clear_s: 1.0    # a protective stop's cause clear this long before the cell resumes
  max_blind_s: 0.5           # a lunge may end this long after its last fresh measurement (the bowl hides the object)
  envelope:                  # Alters that would leave it are refused (tool point, world frame)
    fence_min_m: [0.2, -1.0, -1.0]   # z: the floor is the table plane (table_height_m)
    fence_max_m: [1.5, 1.0, 1.5]
    joint_speed_deg_s: [200, 200, 255, 315, 360, 870]  # the project's, of the order of an arm this size

occupancy:
  voxel_m: 0.015
  bounds_min_m: [0.3, -0.7, 0.0]
  bounds_max_m: [1.3, 0.7, 0.5]
  min_cameras: 3
  max_cameras: 12            # the config's cameras and any that plug in (docs/adding-a-camera.md); at most 32
  diff_threshold: 25
  robot_margin_m: 0.04       # voxels within this of a link cylinder are the robot
  robot_mask_margin_m: 0.015 # pixels within this of a link's silhouette abstain (joint-state age, calibration)
  min_detection_voxels: 3
  threads: 1                 # the per-frame-set work on more threads (docs/occupancy.md)

tracker:
  model: constant_velocity   # or constant_acceleration (then accel_sigma_m_s2 is the initial
                             # acceleration uncertainty and jerk_sigma_m_s3 the process noise)
  measurement_sigma_m: 0.004
  accel_sigma_m_s2: 0.15     # the belt runs at a nearly constant speed
  min_updates: 5
  gate_m: 0.15
  reacquire_after: 10        # detections in a row all outside the gate: start the track again

commander:
  hover_height_m: 0.30
  follow_s: 1.5
  rim_clearance_m: 0.004
  strategy: predicted        # or measured: hold over the last measured position x(t-Δl-Δk); both lunge to the predicted x(t+Δi) (section 3.3)
  lunge_steps: eq_3_5        # N of the lunge from (3.5), or smallest (docs/experiments.md)
  max_impact_sigma_m: 0.05   # no lunge on a track coasting blind: its covariance carried to the
                             # impact (about 10-13 mm converged, 17-26 mm after five updates)
  blend_t_acc_ms: 8          # Paul's case 2 at every replan, case 3 at every plan's goal (0: the seed's constant steps)

# The dynamic tasks (docs/capability.md): the success region of the tool's centre about the
# object's at the touchdown, and the approach. The catch's disc is the bowl's radius
# (robot geometry, 45 mm) less the object's.
tasks:
  catch: {hover_height_m: 0.30}
  scoop: {width_m: 0.11, length_m: 0.10, hover_height_m: 0.08, approach_offset_m: [-0.10, 0.0, 0.0]}  # from the robot's side, low
  trap:  {radius_m: 0.055, hover_height_m: 0.12, exit_y_m: 0.30}  # pinned before the object's centre passes y = 0.30 m

# The spring-mounted (flexible) end effector: its tip sways about the flange as a damped
# oscillator, and its compliant rim recentres an object up to max_deflection_m past the edge.
flexible_effector: {natural_hz: 5.0, damping_ratio: 0.2, max_deflection_m: 0.008}

# `manyeyes calibrate` (docs/calibration.md): the lamp visits a grid of tool positions and blinks.
calibration:
  grid: [4, 4, 4]                  # 64 positions, as in the seed
  box_min_m: [0.55, -0.45, 0.30]   # tool point; the lamp hangs 12 cm below it
  box_max_m: [1.00, 0.45, 0.85]
  blink_half_period_ms: 100        # lit 100 ms, dark 100 ms
  frames_per_state: 6              # lit and dark frames summed at each position
  min_points: 12                   # fewer sightings: the camera is not solved
  max_residual_px: 1.0             # sightings the fit misses by more are outliers
  speed_m_s: 0.4

# `manyeyes collage`: poses that together uncover the background the arm hides.
collage:
  positions_m: [[0.95, 0.0, 0.45], [0.55, 0.85, 0.55], [0.55, -0.85, 0.55], [0.35, 0.6, 1.1], [0.35, -0.6, 1.1]]
  frames_per_pose: 8
  margin_m: 0.02                   # link cylinders inflated by this when marking hidden pixels
  speed_m_s: 0.4
