# MP4 videos of the MuJoCo validations (wbto.simulation.video; rule `video` of
# workflow/rules/videos.smk, `make videos`; docs/validation.md "Videos"). Each frame shows two
# views side by side: a fixed side camera fitted once to the whole motion (plan and simulation)
# and a camera that follows the simulated base. The simulated robot is opaque, the plan a
# transparent ghost of the same robot, the floor force on each sole in contact an arrow.
# Checked against src/wbto/config/video.schema.json (every key is required).
fps: 30                     # frames per second of simulated time (real-time playback); each
                            # frame shows the nearest 1 kHz sample
hold_shown_s: 1.0           # s of the final hold shown after the plan (the rest is cut)
view:                       # size of each of the two views: the frame is 2 width x height
  width_px: 640             # even (H.264 4:2:0 needs even frame sizes)
  height_px: 480            # even
  multisamples: 0           # anti-aliasing samples per pixel. Measured per frame (Talos, 1280 x
                            # 480, loaded machine, llvmpipe): 4 -> 1.91 s, 2 -> 1.80 s, 0 -> 0.96 s
                            # (shadows off as well: 0.41 s, but no sense of height in the jumps)
ghost:                      # the plan: reference joints q_ref, base_ref, base_quat_ref
  alpha: 0.3                # opacity of every ghost geom
  rgb: [0.35, 0.6, 1.0]     # colour of the ghost; null: the robot's own colours
force_arrows:               # floor force on each sole, from a point of the sole along the force
  scale_m_per_n: 0.0003     # arrow length per newton (Talos standing, about 450 N a foot: 0.14 m;
                            # the landing peak of jump_vertical, 6.8 kN: 2 m for a frame or two)
  offset_m: [0.15, 0.0, 0.0]  # start: the sole's centre moved along its x (forward), y (outward),
                            # z (up) axes: in front of the toes, not hidden inside the leg
  width_m: 0.025            # shaft width
  min_force_n: 1.0          # a sole is in contact (and gets an arrow) above this force
  rgba: [0.95, 0.25, 0.1, 1.0]
side_camera:                # fixed, fitted like the motion snapshots' (wbto.simulation.render)
  azimuth_deg: 90.0         # looking along +y: world +x (forward) to the right
  elevation_deg: -8.0
  margin: 0.04              # fraction of the image kept between the robot and the edges
tracking_camera:            # follows the simulated base at a fixed distance and direction
  distance_m: 3.0
  azimuth_deg: 135.0        # 3/4 view from the robot's front right
  elevation_deg: -15.0
  smoothing_s: 0.25         # width of the centred moving average of the base position
  follow_height: false      # false: the look-at height stays the initial base height
overlay: true               # text: robot / experiment / solver / controller, time, plan or hold
encoder:                    # libx264, yuv420p, one thread, bit-exact flags: reproducible bytes
  crf: 20                   # quality: 0 lossless .. 51 worst (18-23 is the usual range)
  preset: medium            # x264 speed / size trade-off
progress_interval_s: 5.0    # wall-clock seconds between progress lines on stderr
