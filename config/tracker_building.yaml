# Colour models of the landmarks of building.yaml, learned from rendered views by
#   python -m anglenav_ros.sim.scene_colours --scene config/building.yaml --out config/tracker_building.yaml
/tracker:
  ros__parameters:
    landmark_ids: [L1, L2, L3, L4, L5, L6, L7, L8, L9, L10, L11]
    camera: {model: cylindrical, width: 1024, height: 256, offset: 0.0, direction: 1,
      horizon_row: 127.5}
    landmarks:
      L1:
        chromaticity: [0.85801, 0.043782]
        covariance: [0.00103095, -6.60225e-05, 0.000978897]
        max_distance: 3.0
        min_brightness: 25.0
        display_bgr: [22, 10, 183]
      L2:
        chromaticity: [0.389041, 0.582125]
        covariance: [0.000929526, -1.32842e-05, 0.0009361]
        max_distance: 3.0
        min_brightness: 25.0
        display_bgr: [9, 183, 122]
      L3:
        chromaticity: [0.046205, 0.046032]
        covariance: [0.000968105, -4.22773e-06, 0.000966965]
        max_distance: 3.0
        min_brightness: 25.0
        display_bgr: [221, 11, 11]
      L4:
        chromaticity: [0.030323, 0.576623]
        covariance: [0.000930682, -1.78647e-05, 0.00092686]
        max_distance: 3.0
        min_brightness: 25.0
        display_bgr: [145, 213, 11]
      L5:
        chromaticity: [0.576899, 0.393559]
        covariance: [0.000924547, -8.30272e-06, 0.000920209]
        max_distance: 3.0
        min_brightness: 25.0
        display_bgr: [11, 149, 219]
      L6:
        chromaticity: [0.043234, 0.846913]
        covariance: [0.000974103, -6.61178e-05, 0.00101772]
        max_distance: 3.0
        min_brightness: 25.0
        display_bgr: [26, 193, 10]
      L7:
        chromaticity: [0.319013, 0.033174]
        covariance: [0.000936251, -1.68764e-05, 0.000947843]
        max_distance: 3.0
        min_brightness: 25.0
        display_bgr: [182, 9, 90]
      L8:
        chromaticity: [0.034511, 0.304607]
        covariance: [0.000935192, -1.21551e-05, 0.00092718]
        max_distance: 3.0
        min_brightness: 25.0
        display_bgr: [219, 101, 11]
      L9:
        chromaticity: [0.766293, 0.194691]
        covariance: [0.000969188, -3.02394e-05, 0.000940708]
        max_distance: 3.0
        min_brightness: 25.0
        display_bgr: [11, 54, 216]
      L10:
        chromaticity: [0.194287, 0.766581]
        covariance: [0.000938057, -2.74509e-05, 0.000962445]
        max_distance: 3.0
        min_brightness: 25.0
        display_bgr: [11, 219, 55]
      L11:
        chromaticity: [0.588049, 0.030038]
        covariance: [0.000925179, -1.69488e-05, 0.000928297]
        max_distance: 3.0
        min_brightness: 25.0
        display_bgr: [143, 11, 220]
    detection: {band_half_height: 0.03, band_offset: 0.0, band_rows: 10, band_vote: 0.5,
      max_gap_px: 1, min_width_px: 2.0, edge_window: 2, strip_rows: 48, min_aspect: 1.0,
      min_fill: 0.45}
    tracking: {frame_period: 0.1, gate_margin: 0.05, max_rate_change: 0.6, width_tolerance: 0.5,
      forget_after: 3.0, ambiguity: 0.8, min_confidence: 0.05}
