%YAML:1.0
---
camera_id: 3
image_width: 640
image_height: 480
camera_matrix: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 5.1953806784720041e+02, 0., 3.1822962682072705e+02, 0.,
       5.1956638349890625e+02, 2.3715087776322358e+02, 0., 0., 1. ]
distortion_coefficients: !!opencv-matrix
   rows: 1
   cols: 5
   dt: d
   data: [ -9.6678493724117756e-02, 8.5656328675636495e-02, 0., 0., 0. ]
# pose: x_camera = rotation_world_to_camera * x_world + translation_world_to_camera (metres)
rotation_world_to_camera: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ -2.3021597288384313e-04, -9.9999993706089996e-01,
       2.6996074100392085e-04, -7.6099732489495242e-01,
       5.5354517460711811e-08, -6.4875501655303069e-01,
       6.4875497570603069e-01, -3.5479316902978838e-04,
       -7.6099727701120934e-01 ]
translation_world_to_camera: !!opencv-matrix
   rows: 3
   cols: 1
   dt: d
   data: [ -6.2786628340542059e-04, 7.0896506809869209e-01,
       2.6770749134673530e+00 ]
points_used: 30
reprojection_rms_px: 1.7029180738901667e-02
calibrated_at: "2026-12-18T02:58:31Z"
method: tsai+lm
