# Landmark tracker configuration (python -m anglenav_ros calibrate writes it).
/tracker:
  ros__parameters:
    landmark_ids: [L1, L2, L3, L4, L5, L6, L7, L8, L9, L10]
    camera: {model: cylindrical, width: 1024, height: 256, offset: 0.0, direction: 1,
      horizon_row: 127.5}
    landmarks:
      L1:
        chromaticity: [0.897336, 0.056502]
        covariance: [0.00104057, -6.75698e-05, 0.000975872]
        max_distance: 3.0
        min_brightness: 25.0
        display_bgr: [10, 13, 195]
      L2:
        chromaticity: [0.48773, 0.487906]
        covariance: [0.000919781, -7.06911e-06, 0.000919843]
        max_distance: 3.0
        min_brightness: 25.0
        display_bgr: [10, 187, 187]
      L3:
        chromaticity: [0.046205, 0.046032]
        covariance: [0.000968105, -4.22773e-06, 0.000966965]
        max_distance: 3.0
        min_brightness: 25.0
        display_bgr: [221, 11, 11]
      L4:
        chromaticity: [0.690116, 0.274034]
        covariance: [0.00094521, -1.68216e-05, 0.000928155]
        max_distance: 3.0
        min_brightness: 25.0
        display_bgr: [11, 87, 219]
      L5:
        chromaticity: [0.056637, 0.897781]
        covariance: [0.000970568, -6.42874e-05, 0.00103679]
        max_distance: 3.0
        min_brightness: 25.0
        display_bgr: [10, 195, 13]
      L6:
        chromaticity: [0.338901, 0.032124]
        covariance: [0.000922882, -1.22485e-05, 0.000934609]
        max_distance: 3.0
        min_brightness: 25.0
        display_bgr: [220, 11, 119]
      L7:
        chromaticity: [0.03247, 0.338754]
        covariance: [0.000932783, -1.13343e-05, 0.000923556]
        max_distance: 3.0
        min_brightness: 25.0
        display_bgr: [219, 118, 11]
      L8:
        chromaticity: [0.273413, 0.690623]
        covariance: [0.000928552, -1.57481e-05, 0.000941749]
        max_distance: 3.0
        min_brightness: 25.0
        display_bgr: [11, 220, 87]
      L9:
        chromaticity: [0.634411, 0.032425]
        covariance: [0.000935775, -2.3759e-05, 0.000936643]
        max_distance: 3.0
        min_brightness: 25.0
        display_bgr: [113, 11, 216]
      L10:
        chromaticity: [0.032365, 0.634542]
        covariance: [0.000933891, -2.14053e-05, 0.000932974]
        max_distance: 3.0
        min_brightness: 25.0
        display_bgr: [115, 219, 11]
    detection: {band_half_height: 0.03, band_offset: 0.0, band_rows: 10, band_vote: 0.5,
      max_gap_px: 1, min_width_px: 2.0, edge_window: 2, strip_rows: 48, min_aspect: 1.0,
      min_fill: 0.45}
    tracking: {frame_period: 0.1, gate_margin: 0.05, max_rate_change: 0.6, width_tolerance: 0.5,
      forget_after: 3.0, ambiguity: 0.8, min_confidence: 0.05}
