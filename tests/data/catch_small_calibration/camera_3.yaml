%YAML:1.0
---
camera_id: 3
image_width: 320
image_height: 240
camera_matrix: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 2.6064133821128121e+02, 0., 1.5883824088644738e+02, 0.,
       2.6061458036476415e+02, 1.1784162439495675e+02, 0., 0., 1. ]
distortion_coefficients: !!opencv-matrix
   rows: 1
   cols: 5
   dt: d
   data: [ -4.7122401218643556e-02, -5.8326702848240465e-02, 0., 0., 0. ]
# pose: x_camera = rotation_world_to_camera * x_world + translation_world_to_camera (metres)
rotation_world_to_camera: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ -6.1731234572843553e-05, -9.9999999800453099e-01,
       1.3423607645239935e-05, -7.5940437836261887e-01,
       3.8145316684781671e-05, -6.5061892738270410e-01,
       6.5061892557236589e-01, -5.0357456042994173e-05,
       -7.5940437920200776e-01 ]
translation_world_to_camera: !!opencv-matrix
   rows: 3
   cols: 1
   dt: d
   data: [ -3.7726767873446190e-04, 7.1386772895410611e-01,
       2.6879437892441613e+00 ]
points_used: 30
reprojection_rms_px: 3.6140143174386116e-02
calibrated_at: "2026-12-16T21:15:05Z"
method: tsai+lm
