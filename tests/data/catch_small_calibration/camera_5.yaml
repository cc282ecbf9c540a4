%YAML:1.0
---
camera_id: 5
image_width: 320
image_height: 240
camera_matrix: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 2.5997967021449034e+02, 0., 1.5806589644891093e+02, 0.,
       2.6003736039695184e+02, 1.1868811598943083e+02, 0., 0., 1. ]
distortion_coefficients: !!opencv-matrix
   rows: 1
   cols: 5
   dt: d
   data: [ -8.7389153354339152e-02, 8.4802739765545664e-03, 0., 0., 0. ]
# pose: x_camera = rotation_world_to_camera * x_world + translation_world_to_camera (metres)
rotation_world_to_camera: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ -7.9323010491625923e-01, 6.0892193753880197e-01,
       2.7320053494062123e-04, 3.1594465406975747e-01,
       4.1195807430252934e-01, -8.5467509650257933e-01,
       -5.2054296289478541e-01, -6.7786770021955134e-01,
       -5.1916317741127860e-01 ]
translation_world_to_camera: !!opencv-matrix
   rows: 3
   cols: 1
   dt: d
   data: [ 6.7286296921349509e-01, -1.8127524704144785e-01,
       2.7061480627893917e+00 ]
points_used: 64
reprojection_rms_px: 2.1259369665199847e-02
calibrated_at: "2026-12-16T21:15:05Z"
method: tsai+lm
