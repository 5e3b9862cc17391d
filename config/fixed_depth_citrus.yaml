# fixed_depth for Mehta & Burks' citrus (sample mean axes d_ox = 74.99, d_oy = 77.31 mm, §7.1).
# Bands: ripe orange = OpenCV hue 8..22 (the simulator's oranges are 22-34 deg = 11-17), unripe green
# 33..56 (lit green fruit; foliage is darker); the trunk (hue ~15, saturation ~0.57) is below sat 170.
/**:
  ros__parameters:
    base_frame: base_link
    method: cone
    d_ox_m: 0.07499
    d_oy_m: 0.07731
    min_visibility: 0.25
    max_rate_hz: 10.0
    median_ksize: 3
    open_px: 3
    close_px: 5
    min_area_px: 60
    max_blobs: 64
    band_stages: [2, 0]
    band_hue_lo: [8, 33]
    band_hue_hi: [22, 56]
    band_sat_min: [170, 100]
    band_val_min: [40, 60]
    # Cluster splitting (picker_core.segmentation): a fruit's disc may lie under a green fruit or off the
    # image, and a blob with one fruit found takes that fruit's outline: the size-prior depth needs the whole
    # outline (citrus bags of 2026-12-17: fixed-camera estimates within 5 cm of a fruit 0.58-0.70 -> 0.66-0.76).
    split_hidden_other_groups: true
    split_max_radius_frac: 1.05
    split_single_outline: true
