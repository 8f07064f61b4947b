# Parameters of the `tracker` node (ros2 run anglenav_ros tracker --ros-args
# --params-file config/tracker.yaml) and the config of the `track` / `calibrate` tools.
#
# Colour models of the lab scene's landmarks (config/lab.yaml: L1 red, L2 green, L3 blue),
# learned with `calibrate` from a rendered view at goal C facing the landmarks:
#   python -m anglenav_ros calibrate view_C.png --region L1:448,112,453,164 \
#     --region L2:571,112,575,164 --region L3:506,100,518,200 --out tracker.yaml
# Recalibrate for real coloured panels (see README, "Tracker").
/tracker:
  ros__parameters:
    # Landmark order (pairs (i, i+1 mod n) in the paper's angular separations).
    landmark_ids: [L1, L2, L3]
    # Camera model. cylindrical: width, height, offset (rad), direction (+1/-1),
    # horizon_row (-1 = middle row). catadioptric: cx, cy, r_inner, r_outer, offset,
    # direction, image_width/image_height (0 = any), unwrap_width, unwrap_height.
    camera:
      model: cylindrical
      width: 1024
      height: 256
      offset: 0.0
      direction: 1
      horizon_row: -1.0
    # One Gaussian in rg-chromaticity (r, g) = (R, G) / (R + G + B) per landmark:
    # mean, covariance [s_rr, s_rg, s_gg] (learned spread + 0.03^2 tolerance),
    # Mahalanobis gate, darkest usable pixel (brightest channel), drawing colour (BGR).
    landmarks:
      L1:
        chromaticity: [0.740019, 0.110268]
        covariance: [0.00100574, -6.17464e-05, 0.000980652]
        max_distance: 3.0
        min_brightness: 25.0
        display_bgr: [34, 25, 166]
      L2:
        chromaticity: [0.149149, 0.628665]
        covariance: [0.000956202, -3.40892e-05, 0.000970156]
        max_distance: 3.0
        min_brightness: 25.0
        display_bgr: [50, 142, 34]
      L3:
        chromaticity: [0.066956, 0.27561]
        covariance: [0.000962421, -2.29388e-05, 0.000951451]
        max_distance: 3.0
        min_brightness: 25.0
        display_bgr: [158, 66, 16]
    detection:
      band_half_height: 0.03   # horizon band half height, fraction of the image height
      band_offset: 0.0         # band centre - horizon, fraction of the height (< 0: higher)
      band_rows: 10            # rows classified in the band (and used for sub-pixel edges)
      band_vote: 0.5           # fraction of band rows that must agree on a column
      max_gap_px: 1            # gaps closed inside a run of landmark columns
      min_width_px: 2.0        # narrower runs are noise
      edge_window: 2           # pixels each side of an edge in the coverage sum
      strip_rows: 48           # rows sampled to measure a blob's shape
      min_aspect: 1.0          # least height / width of a landmark blob
      min_fill: 0.45           # least fill of its bounding box
      reference_brightness: 0.0  # median brightness each panorama is scaled to (calibrate sets it; 0 = off)
    tracking:
      frame_period: 0.1        # s between frames without time stamps
      gate_margin: 0.05        # rad, search gate around the prediction ...
      max_rate_change: 0.6     # rad/s ... grows this fast while the landmark is unseen
      width_tolerance: 0.5     # std of log(width / track width)
      forget_after: 3.0        # s unseen before the landmark is searched afresh
      ambiguity: 0.8           # no track: a rival blob this good means "missing"
      min_confidence: 0.05     # weaker detections are reported missing
      # Filter gains (rarely changed; see TrackingSettings in vision/tracker_config.py).
      width_gain: 0.4          # alpha-beta gains on the log apparent width, per view
      width_rate_gain: 0.08
      max_width_rate: 1.0      # 1/s, largest rate of change of log width kept
      width_noise_px: 0.2      # least width noise of a clean blob: px ...
      width_noise_fraction: 0.02  # ... plus this fraction of the width
      max_occluded_time: 2.0   # s narrower than predicted before the new width is taken
      width_rate_memory: 1.0   # s, decay of the width rate while the landmark is missing
      prediction_noise_px: 0.5 # least bearing prediction noise one frame on
      rate_noise: 0.03         # rad/s, bearing-rate error over unseen frames ...
      bearing_acceleration: 0.3  # rad/s^2 ... and half this acceleration
      side_prior: 0.95         # an occluder stays on the side it was on
    # The node's own parameters (ignored by track and calibrate).
    autostart: true            # configure and activate at start-up (false: lifecycle manager)
    transport: raw             # raw: subscribes <image>; compressed: <image>/compressed
    base_frame: base_link      # frame_id of the bearings (values are base-frame bearings)
    marker_frame: base_link    # frame of the RViz bearing rays
    marker_length: 3.0         # m, length of each ray
    max_image_pixels: 16777216 # larger images are refused before decoding
    expected_rate: 0.0         # Hz, camera frame rate for the missing-frame check (0: learnt)
    diagnostic_updater:
      period: 1.0              # s between /diagnostics messages
