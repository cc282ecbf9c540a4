%YAML:1.0
---
camera_id: 1
image_width: 320
image_height: 240
camera_matrix: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 2.5975987076055526e+02, 0., 1.5761979423037280e+02, 0.,
       2.5960335797735507e+02, 1.2198179761467186e+02, 0., 0., 1. ]
distortion_coefficients: !!opencv-matrix
   rows: 1
   cols: 5
   dt: d
   data: [ -1.1533465153772882e-01, 2.5481579816469374e-01, 0., 0., 0. ]
# pose: x_camera = rotation_world_to_camera * x_world + translation_world_to_camera (metres)
rotation_world_to_camera: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 9.5821073379949284e-01, -2.8605799298521289e-01,
       -1.7361683991570500e-03, -2.4146713454941601e-01,
       -8.0556041885272645e-01, -5.4107858441294332e-01,
       1.5338126536162283e-01, 5.1888653502195681e-01,
       -8.4097024394979425e-01 ]
translation_world_to_camera: !!opencv-matrix
   rows: 3
   cols: 1
   dt: d
   data: [ -8.0793389878732635e-01, 2.4076691272351516e-01,
       2.8157846757398173e+00 ]
points_used: 50
reprojection_rms_px: 3.3681108021150756e-02
calibrated_at: "2026-12-16T21:15:05Z"
method: tsai+lm
