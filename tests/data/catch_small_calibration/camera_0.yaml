%YAML:1.0
---
camera_id: 0
image_width: 320
image_height: 240
camera_matrix: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 2.6025137377141715e+02, 0., 1.6118452886808876e+02, 0.,
       2.6044512567761632e+02, 1.1738930630717854e+02, 0., 0., 1. ]
distortion_coefficients: !!opencv-matrix
   rows: 1
   cols: 5
   dt: d
   data: [ -8.0476023990266238e-02, -3.0880493773159375e-02, 0., 0., 0. ]
# pose: x_camera = rotation_world_to_camera * x_world + translation_world_to_camera (metres)
rotation_world_to_camera: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 2.0538367490351150e-04, 9.9999993890258687e-01,
       2.8286457773005723e-04, 8.9993325387418710e-01,
       -6.1494817976450507e-05, -4.3602767663280778e-01,
       -4.3602763259793914e-01, 3.4411220642881647e-04,
       -8.9993321152062522e-01 ]
translation_world_to_camera: !!opencv-matrix
   rows: 3
   cols: 1
   dt: d
   data: [ -1.0615981554267203e-03, -7.0976553297978162e-01,
       3.1232943907775050e+00 ]
points_used: 36
reprojection_rms_px: 2.7483453897946136e-02
calibrated_at: "2026-12-16T21:15:05Z"
method: tsai+lm
