%YAML:1.0
---
camera_id: 0
image_width: 640
image_height: 480
camera_matrix: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 5.2010679121296971e+02, 0., 3.2265446793686749e+02, 0.,
       5.2017995751855790e+02, 2.3706410632347911e+02, 0., 0., 1. ]
distortion_coefficients: !!opencv-matrix
   rows: 1
   cols: 5
   dt: d
   data: [ -9.0990449461124973e-02, 2.1417262395726930e-02, 0., 0., 0. ]
# pose: x_camera = rotation_world_to_camera * x_world + translation_world_to_camera (metres)
rotation_world_to_camera: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 2.7164866722986011e-05, 9.9999999918629201e-01,
       -2.9824255637237417e-05, 9.0151030580154135e-01,
       -3.7396081551042414e-05, -4.3275763093808556e-01,
       -4.3275763170125747e-01, -1.5131070451971339e-05,
       -9.0151030608383464e-01 ]
translation_world_to_camera: !!opencv-matrix
   rows: 3
   cols: 1
   dt: d
   data: [ 1.9191167452981328e-04, -7.2120723384214369e-01,
       3.1191338823356798e+00 ]
points_used: 36
reprojection_rms_px: 1.7646900150911447e-02
calibrated_at: "2026-12-18T02:58:31Z"
method: tsai+lm
