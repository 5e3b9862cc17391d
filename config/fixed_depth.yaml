# fixed_depth (issue 5) on the tomato robot: the mast camera as a second global source.
# Depth from the fruit's image outline and the crop's mean size (Mehta & Burks eq. 6-9); method:
#   cone (default; eq. 6 made perspective-exact for a sphere) | ellipse (eq. 6 on the fitted contour
#   ellipse, App. A) | raw_area (eq. 6-7 from the pixel area; biased by sqrt(gamma_A) under occlusion).
# Greenhouse tomatoes are 6-8 cm: the 7 cm prior alone brings up to +-14 % depth error.
# For Mehta's citrus use config/fixed_depth_citrus.yaml.
/**:
  ros__parameters:
    base_frame: base_link
    method: cone
    d_ox_m: 0.07
    d_oy_m: 0.07
    min_visibility: 0.25
    max_rate_hz: 10.0
    median_ksize: 3
    open_px: 3
    close_px: 5
    min_area_px: 60
    max_blobs: 64
    band_stages: [2, 1, 0]
    band_hue_lo: [155, 4, 33]
    band_hue_hi: [3, 28, 56]
    band_sat_min: [90, 100, 100]
    band_val_min: [30, 40, 60]
    # Cluster splitting (picker_core.segmentation): a fruit's disc may lie under a green fruit or off the
    # image, and a blob with one fruit found takes that fruit's outline: the size-prior depth needs the whole
    # outline (citrus bags of 2026-12-17: fixed-camera estimates within 5 cm of a fruit 0.58-0.70 -> 0.66-0.76).
    split_hidden_other_groups: true
    split_max_radius_frac: 1.05
    split_single_outline: true
