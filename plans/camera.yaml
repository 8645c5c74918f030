# The top-view RGB-D camera over the workbench (docs/camera.md): a Kinect-class sensor,
# 640x480 colour and depth at 30 Hz, 60 deg horizontal field of view, 1 m above the bench top,
# looking straight down at the grid centre. A 25 mm block is then 14 px wide.
# Read by foon_drake/perceive/calibration.py; rendered by foon_drake/camera/render.py.
# World frame of plans/workcell.yaml (metres); image up points towards the robot (-x), so
# the image shows the bench as the human sees it (G1 top left).
camera:
  width: 640
  height: 480
  horizontal_fov_deg: 60.0
  rate_hz: 30.0
  position: [0.40, 0.0, 1.75]   # above G5, the bench top is at z = 0.75
  look_at: [0.40, 0.0, 0.75]
  up: [-1.0, 0.0, 0.0]          # image up, in the world: towards the robot
  depth_range: [0.3, 4.0]       # m; nearer or farther is "no depth" (0 in the depth image)

# What the simulated sensor adds (foon-drake record --camera).
noise:
  depth_sigma: 0.002            # m per pixel at 1 m (Kinect-class: a few mm), grows with depth^2
  colour_sigma: 2.0             # 8-bit levels per pixel and channel
  blur_sigma_px: 0.5            # Gaussian blur of the colour image (lens and demosaicing)
