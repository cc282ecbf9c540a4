# tests/data/small_cell.yaml: config/cell.yaml with 320x240 cameras (focal 260 px) and no
# sensor noise, so recordings of it stay small (tests/data/README.md).
# The simulated many-eyed workcell. Lengths in metres, angles in degrees.
# Timing numbers (Δs, Δq, Δc, Δf, deadlines, budgets) are not here: they are the topic
# contracts in qos/manyeyes_profiles.xml.

table_height_m: 0.0      # the belt the object rides on; the robot base stands on the same floor
demo_duration_s: 5.0

# Six cameras on the cube frame around the cell (the cell spans x -0.7..1.5, y -1.0..1.0,
# z 0..1.5; the frame stands 0.5 m beyond it horizontally and 1.0 m above it): four on the
# top edges, two on vertical edges at mid height, all aimed inward at the work area.
cameras:
  - {id: 0, position_m: [2.0, 0.0, 2.5],   look_at_m: [0.85, 0.0, 0.1], focal_px: 260, width: 320, height: 240, principal_point_px: [161.1, 118.5], distortion: [-0.090, 0.012, 0, 0, 0]}
  - {id: 1, position_m: [0.4, -1.5, 2.5],  look_at_m: [0.85, 0.0, 0.1], focal_px: 260, width: 320, height: 240, principal_point_px: [158.2, 120.3], distortion: [-0.085, 0.010, 0, 0, 0]}
  - {id: 2, position_m: [0.4, 1.5, 2.5],   look_at_m: [0.85, 0.0, 0.1], focal_px: 260, width: 320, height: 240, principal_point_px: [160.4, 121.0], distortion: [-0.095, 0.014, 0, 0, 0]}
  - {id: 3, position_m: [-1.2, 0.0, 2.5],  look_at_m: [0.85, 0.0, 0.1], focal_px: 260, width: 320, height: 240, principal_point_px: [158.8, 118.1], distortion: [-0.080, 0.009, 0, 0, 0]}
  - {id: 4, position_m: [2.0, -1.5, 1.25], look_at_m: [0.85, 0.0, 0.1], focal_px: 260, width: 320, height: 240, principal_point_px: [160.8, 120.6], distortion: [-0.100, 0.015, 0, 0, 0]}
  - {id: 5, position_m: [2.0, 1.5, 1.25],  look_at_m: [0.85, 0.0, 0.1], focal_px: 260, width: 320, height: 240, principal_point_px: [157.9, 118.9], distortion: [-0.088, 0.011, 0, 0, 0]}

# The seed's catch experiment: a 70 mm cylinder dragged in a straight line by a belt.
objects:
  - {radius_m: 0.035, height_m: 0.06, start_m: [0.85, -0.30, 0.0], velocity_m_s: [0.0, 0.09, 0.0], brightness: 30}

render:
  noise_sigma: 0.0
  gain_flicker: 0.0         # no flicker either: frames compress to almost nothing
  seed: 1

robot:
  # tool pointing down, about 0.45 m above the belt
  home_joints_deg: [0, 20, 85, 0, 75, 0]
  alter_max_step_mm: 2.0     # d: 2 mm per Alter at Δc = 4 ms allows 500 mm/s (eq. 3.6)
  # motion_lag_ms: 140       # simulate another Δf than the alter_command contract promises
  # (the trajectory cycle is the joint_state contract's period, 16 ms as in chapter 2)

occupancy:
  voxel_m: 0.015
  bounds_min_m: [0.3, -0.7, 0.0]
  bounds_max_m: [1.3, 0.7, 0.5]
  min_cameras: 3
  diff_threshold: 25
  robot_margin_m: 0.04       # voxels within this of a link cylinder are the robot
  robot_mask_margin_m: 0.015 # pixels within this of a link's silhouette abstain (joint-state age, calibration)
  min_detection_voxels: 3

tracker:
  measurement_sigma_m: 0.004
  accel_sigma_m_s2: 0.15     # the belt runs at a nearly constant speed
  min_updates: 5
  gate_m: 0.15

commander:
  hover_height_m: 0.30
  follow_s: 1.5
  rim_clearance_m: 0.004
  strategy: predicted
