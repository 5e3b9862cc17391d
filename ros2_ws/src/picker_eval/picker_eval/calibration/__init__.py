"""The rig calibration procedure: point targets seen by each camera (targets), the rig fitted to them, the
range correction re-fitted and the config overlay written (procedure); run by picker_eval.calibrate_rig."""
