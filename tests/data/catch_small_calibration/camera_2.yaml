%YAML:1.0
---
camera_id: 2
image_width: 320
image_height: 240
camera_matrix: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 2.6012861325484477e+02, 0., 1.6106432278636561e+02, 0.,
       2.6018366714112562e+02, 1.2192888848942576e+02, 0., 0., 1. ]
distortion_coefficients: !!opencv-matrix
   rows: 1
   cols: 5
   dt: d
   data: [ -1.1166258919161438e-01, 2.0912975764516067e-01, 0., 0., 0. ]
# pose: x_camera = rotation_world_to_camera * x_world + translation_world_to_camera (metres)
rotation_world_to_camera: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ -9.5829113724774873e-01, -2.8578769979786534e-01,
       1.8673287505641808e-03, -2.4085186887861959e-01,
       8.0406251972387011e-01, -5.4357505611734780e-01,
       1.5384561589494083e-01, -5.2135290832558601e-01,
       -8.3935848804331492e-01 ]
translation_world_to_camera: !!opencv-matrix
   rows: 3
   cols: 1
   dt: d
   data: [ 8.0719060565499079e-01, 2.4896337117814094e-01,
       2.8198551269077470e+00 ]
points_used: 50
reprojection_rms_px: 3.0653794889221025e-02
calibrated_at: "2026-12-17T02:06:41Z"
method: tsai+lm
