%YAML:1.0
---
camera_id: 3
image_width: 320
image_height: 240
camera_matrix: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 2.6064632410737096e+02, 0., 1.5884057079491095e+02, 0.,
       2.6061712467845973e+02, 1.1779014357482426e+02, 0., 0., 1. ]
distortion_coefficients: !!opencv-matrix
   rows: 1
   cols: 5
   dt: d
   data: [ -5.0563416541128316e-02, 1.0827492161611069e-02, 0., 0., 0. ]
# pose: x_camera = rotation_world_to_camera * x_world + translation_world_to_camera (metres)
rotation_world_to_camera: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ -7.1597612769569961e-05, -9.9999999713768639e-01,
       2.4462403681773173e-05, -7.5927496150630991e-01,
       3.8442877502219246e-05, -6.5076995271120019e-01,
       6.5076994990808723e-01, -6.5167265690178715e-05,
       -7.5927496208544487e-01 ]
translation_world_to_camera: !!opencv-matrix
   rows: 3
   cols: 1
   dt: d
   data: [ -4.0182374509450442e-04, 7.1439820705824630e-01,
       2.6877324642280871e+00 ]
points_used: 30
reprojection_rms_px: 3.6229999423394880e-02
calibrated_at: "2026-12-17T02:06:41Z"
method: tsai+lm
