%YAML:1.0
---
camera_id: 5
image_width: 320
image_height: 240
camera_matrix: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 2.5997858501062007e+02, 0., 1.5803721751955709e+02, 0.,
       2.6004322571678676e+02, 1.1875660509468501e+02, 0., 0., 1. ]
distortion_coefficients: !!opencv-matrix
   rows: 1
   cols: 5
   dt: d
   data: [ -8.8782488963456488e-02, 1.4469871745530142e-02, 0., 0., 0. ]
# pose: x_camera = rotation_world_to_camera * x_world + translation_world_to_camera (metres)
rotation_world_to_camera: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ -7.9328409537883582e-01, 6.0885161576882008e-01,
       2.3236755187405192e-04, 3.1606995543666139e-01,
       4.1213955886280579e-01, -8.5454126131547270e-01,
       -5.2038459555337468e-01, -6.7782054704476813e-01,
       -5.1938346018590353e-01 ]
translation_world_to_camera: !!opencv-matrix
   rows: 3
   cols: 1
   dt: d
   data: [ 6.7315016540149664e-01, -1.8197193631155906e-01,
       2.7060092986921629e+00 ]
points_used: 64
reprojection_rms_px: 2.0730821713272906e-02
calibrated_at: "2026-12-17T02:06:41Z"
method: tsai+lm
