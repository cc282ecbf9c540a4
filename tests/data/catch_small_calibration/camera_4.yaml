%YAML:1.0
---
camera_id: 4
image_width: 320
image_height: 240
camera_matrix: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 2.5988163703649593e+02, 0., 1.6059860279385467e+02, 0.,
       2.5993760990715072e+02, 1.2052544342176417e+02, 0., 0., 1. ]
distortion_coefficients: !!opencv-matrix
   rows: 1
   cols: 5
   dt: d
   data: [ -9.8505977010376958e-02, -2.3821717940801070e-03, 0., 0., 0. ]
# pose: x_camera = rotation_world_to_camera * x_world + translation_world_to_camera (metres)
rotation_world_to_camera: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 7.9317850722034733e-01, 6.0898915172321544e-01,
       -2.6223489569272536e-04, 3.1630336803962605e-01,
       -4.1233751935101681e-01, -8.5435937959516706e-01,
       -5.2040372313281036e-01, 6.7757655155627106e-01,
       -5.1968257785942851e-01 ]
translation_world_to_camera: !!opencv-matrix
   rows: 3
   cols: 1
   dt: d
   data: [ -6.7250356643946219e-01, -1.8277160477317675e-01,
       2.7053737289092314e+00 ]
points_used: 64
reprojection_rms_px: 2.4264836653004218e-02
calibrated_at: "2026-12-16T21:15:05Z"
method: tsai+lm
