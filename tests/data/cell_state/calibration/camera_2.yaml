%YAML:1.0
---
camera_id: 2
image_width: 640
image_height: 480
camera_matrix: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 5.1995855979187377e+02, 0., 3.2079238887463134e+02, 0.,
       5.2001870796287733e+02, 2.4352824138095602e+02, 0., 0., 1. ]
distortion_coefficients: !!opencv-matrix
   rows: 1
   cols: 5
   dt: d
   data: [ -1.0518950760869097e-01, 6.6531830022219809e-02, 0., 0., 0. ]
# pose: x_camera = rotation_world_to_camera * x_world + translation_world_to_camera (metres)
rotation_world_to_camera: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ -9.5762930215067310e-01, -2.8800220800013432e-01,
       -9.2078741409302479e-04, -2.4102270957131938e-01,
       8.0316079615528091e-01, -5.4483097286233217e-01,
       1.5765206352380573e-01, -5.2152417365474357e-01,
       -8.3854538527167599e-01 ]
translation_world_to_camera: !!opencv-matrix
   rows: 3
   cols: 1
   dt: d
   data: [ 8.1740492799314102e-01, 2.5369725080036565e-01,
       2.8151678911245841e+00 ]
points_used: 50
reprojection_rms_px: 1.8708521305453626e-02
calibrated_at: "2026-12-18T02:58:31Z"
method: tsai+lm
