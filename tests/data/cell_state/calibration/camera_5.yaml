%YAML:1.0
---
camera_id: 5
image_width: 640
image_height: 480
camera_matrix: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 5.1970437812905323e+02, 0., 3.1663349377213194e+02, 0.,
       5.1967589489187583e+02, 2.3799432052887352e+02, 0., 0., 1. ]
distortion_coefficients: !!opencv-matrix
   rows: 1
   cols: 5
   dt: d
   data: [ -8.3151405054804256e-02, -1.3938409521022007e-02, 0., 0., 0. ]
# pose: x_camera = rotation_world_to_camera * x_world + translation_world_to_camera (metres)
rotation_world_to_camera: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ -7.9339282709793868e-01, 6.0870993928224115e-01,
       1.7812509924324286e-04, 3.1601090942830434e-01,
       4.1213883959153147e-01, -8.5456344528796824e-01,
       -5.2025467516576618e-01, -6.7794821831697183e-01,
       -5.1934698059101803e-01 ]
translation_world_to_camera: !!opencv-matrix
   rows: 3
   cols: 1
   dt: d
   data: [ 6.7338782580331258e-01, -1.8186616161446581e-01,
       2.7052017252780289e+00 ]
points_used: 64
reprojection_rms_px: 1.6067745454564332e-02
calibrated_at: "2026-12-18T02:58:31Z"
method: tsai+lm
