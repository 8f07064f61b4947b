# Colour models of the landmarks of building_l.yaml, learned from rendered views by
#   python -m anglenav_ros.sim.scene_colours --scene config/building_l.yaml --out config/tracker_building_l.yaml
/tracker:
  ros__parameters:
    landmark_ids: [A1, A2, A3, A4, B1, B2, B3, B4, C1, C2, C3]
    camera: {model: cylindrical, width: 1024, height: 256, offset: 0.0, direction: 1,
      horizon_row: 127.5}
    landmarks:
      A1:
        chromaticity: [0.85709, 0.04385]
        covariance: [0.00100008, -5.03453e-05, 0.000959226]
        max_distance: 3.0
        min_brightness: 25.0
        display_bgr: [25, 11, 219]
      A2:
        chromaticity: [0.388538, 0.581233]
        covariance: [0.000923316, -1.07208e-05, 0.000929298]
        max_distance: 3.0
        min_brightness: 25.0
        display_bgr: [11, 206, 137]
      A3:
        chromaticity: [0.046205, 0.046032]
        covariance: [0.000968105, -4.22773e-06, 0.000966965]
        max_distance: 3.0
        min_brightness: 25.0
        display_bgr: [221, 11, 11]
      A4:
        chromaticity: [0.03041, 0.576519]
        covariance: [0.000932253, -1.87318e-05, 0.000928184]
        max_distance: 3.0
        min_brightness: 25.0
        display_bgr: [140, 206, 11]
      B1:
        chromaticity: [0.576899, 0.393559]
        covariance: [0.000924547, -8.30272e-06, 0.000920209]
        max_distance: 3.0
        min_brightness: 25.0
        display_bgr: [11, 149, 219]
      B2:
        chromaticity: [0.044349, 0.846008]
        covariance: [0.000966246, -5.83936e-05, 0.00100492]
        max_distance: 3.0
        min_brightness: 25.0
        display_bgr: [27, 207, 11]
      B3:
        chromaticity: [0.319018, 0.03303]
        covariance: [0.000937799, -1.78637e-05, 0.000950553]
        max_distance: 3.0
        min_brightness: 25.0
        display_bgr: [179, 9, 88]
      B4:
        chromaticity: [0.034004, 0.304783]
        covariance: [0.000949562, -1.74419e-05, 0.000937499]
        max_distance: 3.0
        min_brightness: 25.0
        display_bgr: [173, 80, 9]
      C1:
        chromaticity: [0.76633, 0.194519]
        covariance: [0.000963548, -2.7863e-05, 0.000937529]
        max_distance: 3.0
        min_brightness: 25.0
        display_bgr: [11, 56, 221]
      C2:
        chromaticity: [0.194191, 0.766478]
        covariance: [0.000944499, -3.24548e-05, 0.000973249]
        max_distance: 3.0
        min_brightness: 25.0
        display_bgr: [11, 205, 52]
      C3:
        chromaticity: [0.588118, 0.029812]
        covariance: [0.000934395, -2.2794e-05, 0.000938298]
        max_distance: 3.0
        min_brightness: 25.0
        display_bgr: [120, 10, 184]
    detection: {band_half_height: 0.03, band_offset: 0.0, band_rows: 10, band_vote: 0.5,
      max_gap_px: 1, min_width_px: 2.0, edge_window: 2, strip_rows: 48, min_aspect: 1.0,
      min_fill: 0.45}
    tracking: {frame_period: 0.1, gate_margin: 0.05, max_rate_change: 0.6, width_tolerance: 0.5,
      forget_after: 3.0, ambiguity: 0.8, min_confidence: 0.05}
