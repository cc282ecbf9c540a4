%YAML:1.0
---
camera_id: 2
image_width: 320
image_height: 240
camera_matrix: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 2.6011163675651477e+02, 0., 1.6098561218823866e+02, 0.,
       2.6017010982359130e+02, 1.2200142937164465e+02, 0., 0., 1. ]
distortion_coefficients: !!opencv-matrix
   rows: 1
   cols: 5
   dt: d
   data: [ -1.1354311693465555e-01, 2.1891060064969636e-01, 0., 0., 0. ]
# pose: x_camera = rotation_world_to_camera * x_world + translation_world_to_camera (metres)
rotation_world_to_camera: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ -9.5824185212720669e-01, -2.8595439164377240e-01,
       1.6244172676160326e-03, -2.4090800142608976e-01,
       8.0420347688022265e-01, -5.4334160766744821e-01,
       1.5406455686077347e-01, -5.2104400358645342e-01,
       -8.3951013016275899e-01 ]
translation_world_to_camera: !!opencv-matrix
   rows: 3
   cols: 1
   dt: d
   data: [ 8.0803340799376555e-01, 2.4819049919465341e-01,
       2.8194963917680105e+00 ]
points_used: 50
reprojection_rms_px: 3.0513215665631064e-02
calibrated_at: "2026-12-16T21:15:05Z"
method: tsai+lm
