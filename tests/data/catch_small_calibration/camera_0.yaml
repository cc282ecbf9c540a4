%YAML:1.0
---
camera_id: 0
image_width: 320
image_height: 240
camera_matrix: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 2.6024788845609822e+02, 0., 1.6118264391677653e+02, 0.,
       2.6044298230985470e+02, 1.1741093652760978e+02, 0., 0., 1. ]
distortion_coefficients: !!opencv-matrix
   rows: 1
   cols: 5
   dt: d
   data: [ -8.0718352063391868e-02, -2.8872446919187587e-02, 0., 0., 0. ]
# pose: x_camera = rotation_world_to_camera * x_world + translation_world_to_camera (metres)
rotation_world_to_camera: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 1.9726702616126380e-04, 9.9999994200445108e-01,
       2.7762711564317550e-04, 8.9996867194346919e-01,
       -5.6501337255820378e-05, -4.3595456911002445e-01,
       -4.3595452814029667e-01, 3.3585516795067542e-04,
       -8.9996863089514312e-01 ]
translation_world_to_camera: !!opencv-matrix
   rows: 3
   cols: 1
   dt: d
   data: [ -1.0361302274002754e-03, -7.1002288023812798e-01,
       3.1232255037904628e+00 ]
points_used: 36
reprojection_rms_px: 2.7518286020162961e-02
calibrated_at: "2026-12-17T02:06:41Z"
method: tsai+lm
