%YAML:1.0
---
camera_id: 1
image_width: 640
image_height: 480
camera_matrix: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 5.1982651600786028e+02, 0., 3.1699613647233741e+02, 0.,
       5.1979455094322429e+02, 2.4161394905372285e+02, 0., 0., 1. ]
distortion_coefficients: !!opencv-matrix
   rows: 1
   cols: 5
   dt: d
   data: [ -8.2202915562949563e-02, -4.8058059770731042e-02, 0., 0., 0. ]
# pose: x_camera = rotation_world_to_camera * x_world + translation_world_to_camera (metres)
rotation_world_to_camera: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 9.5776920612054339e-01, -2.8753797060925279e-01,
       2.5152561657108179e-04, -2.4083796078969880e-01,
       -8.0269195462110721e-01, -5.4560306325130226e-01,
       1.5708349515427414e-01, 5.2250123583055519e-01,
       -8.3804369462794637e-01 ]
translation_world_to_camera: !!opencv-matrix
   rows: 3
   cols: 1
   dt: d
   data: [ -8.1517645825180574e-01, 2.5641753957558955e-01,
       2.8149319190129338e+00 ]
points_used: 50
reprojection_rms_px: 1.8018096564331398e-02
calibrated_at: "2026-12-18T02:58:31Z"
method: tsai+lm
