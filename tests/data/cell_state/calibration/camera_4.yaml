%YAML:1.0
---
camera_id: 4
image_width: 640
image_height: 480
camera_matrix: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 5.1998016001692110e+02, 0., 3.2213409648331714e+02, 0.,
       5.1997404497017851e+02, 2.4143774879691699e+02, 0., 0., 1. ]
distortion_coefficients: !!opencv-matrix
   rows: 1
   cols: 5
   dt: d
   data: [ -9.8304947721403232e-02, 6.9468771370134698e-03, 0., 0., 0. ]
# pose: x_camera = rotation_world_to_camera * x_world + translation_world_to_camera (metres)
rotation_world_to_camera: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 7.9363593116773534e-01, 6.0839297230568268e-01,
       -2.9290760397526587e-06, 3.1596409888667792e-01,
       -4.1217268498247334e-01, -8.5456443055457731e-01,
       -5.1991220121694803e-01, 6.7821211210313548e-01,
       -5.1934538991152324e-01 ]
translation_world_to_camera: !!opencv-matrix
   rows: 3
   cols: 1
   dt: d
   data: [ -6.7472406476796720e-01, -1.8201559972840259e-01,
       2.7059972847814340e+00 ]
points_used: 64
reprojection_rms_px: 1.7927934574813280e-02
calibrated_at: "2026-12-18T02:58:31Z"
method: tsai+lm
