%YAML:1.0
---
camera_id: 1
image_width: 320
image_height: 240
camera_matrix: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 2.5975539323217589e+02, 0., 1.5763533991704207e+02, 0.,
       2.5959347534736867e+02, 1.2207191887545079e+02, 0., 0., 1. ]
distortion_coefficients: !!opencv-matrix
   rows: 1
   cols: 5
   dt: d
   data: [ -1.1578356326518204e-01, 2.5353931863509183e-01, 0., 0., 0. ]
# pose: x_camera = rotation_world_to_camera * x_world + translation_world_to_camera (metres)
rotation_world_to_camera: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 9.5820368595741690e-01, -2.8608193928055753e-01,
       -1.6793555595752750e-03, -2.4151063606319167e-01,
       -8.0574189846463928e-01, -5.4078887352362581e-01,
       1.5335680254221767e-01, 5.1859147416446683e-01,
       -8.4115668816098299e-01 ]
translation_world_to_camera: !!opencv-matrix
   rows: 3
   cols: 1
   dt: d
   data: [ -8.0810665811086257e-01, 2.3978301705604357e-01,
       2.8157794582606033e+00 ]
points_used: 50
reprojection_rms_px: 3.3634433137505131e-02
calibrated_at: "2026-12-17T02:06:41Z"
method: tsai+lm
