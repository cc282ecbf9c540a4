%YAML:1.0
---
camera_id: 4
image_width: 320
image_height: 240
camera_matrix: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 2.5985625508639350e+02, 0., 1.6059094898892525e+02, 0.,
       2.5991266079922872e+02, 1.2051357618873692e+02, 0., 0., 1. ]
distortion_coefficients: !!opencv-matrix
   rows: 1
   cols: 5
   dt: d
   data: [ -9.8184217606532592e-02, -4.1947588521711633e-03, 0., 0., 0. ]
# pose: x_camera = rotation_world_to_camera * x_world + translation_world_to_camera (metres)
rotation_world_to_camera: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 7.9316120339815821e-01, 6.0901167994413763e-01,
       -2.8127496196529104e-04, 3.1628715292028253e-01,
       -4.1231887863558569e-01, -8.5437437884002265e-01,
       -5.2043995073549765e-01, 6.7756764681639903e-01,
       -5.1965790830711034e-01 ]
translation_world_to_camera: !!opencv-matrix
   rows: 3
   cols: 1
   dt: d
   data: [ -6.7242072278127318e-01, -1.8265897013058072e-01,
       2.7052200911438042e+00 ]
points_used: 64
reprojection_rms_px: 2.4191258692664717e-02
calibrated_at: "2026-12-17T02:06:41Z"
method: tsai+lm
