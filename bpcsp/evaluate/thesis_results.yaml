# Published results of the thesis "Back-Projective Priming" (chapter 6, tables 6.1-6.7),
# transcribed exactly as printed: rates in percent, translation error in metres,
# rotation error in degrees (the thesis's sum of |droll| + |dpitch| + |dyaw|).
# "NA" is printed where a cell had no true positive.  `decimals` is the number of
# decimals the thesis prints, so a figure re-printed with it reads as in the thesis.
# Each table lists its row and column labels; `data` holds, per thesis method, one
# list per row, aligned with `columns`.
#
# Known inconsistency kept as printed: BP-Priming, 85 deg, decoy reads 52.0 % in
# Table 6.3 but 52.5 % in Table 6.7 (with 40 images per cell only multiples of 2.5 %
# are possible, so 6.3's figure is presumably a typo).
source: "Back-Projective Priming (thesis), chapter 6, tables 6.1-6.7"
methods: [Baseline, BP-Priming]
tables:
  "6.1":
    title: True-Positive Rate by Angle and Distance
    unit: "%"
    decimals: 0
    rows: [1.5 m, 1.75 m, 2.0 m, 2.25 m, All]
    columns: [0°, 45°, 85°, All]
    data:
      Baseline:
        - [40, 44, 48, 44]
        - [40, 52, 40, 44]
        - [36, 40, 50, 42]
        - [34, 44, 54, 44]
        - [38, 45, 48, 44]
      BP-Priming:
        - [78, 92, 54, 75]
        - [70, 82, 32, 61]
        - [58, 74, 10, 47]
        - [58, 42, 4, 35]
        - [66, 73, 25, 55]
  "6.2":
    title: False-Positive Rate by Angle and Distance
    unit: "%"
    decimals: 1
    rows: [1.5 m, 1.75 m, 2.0 m, 2.25 m, All]
    columns: [0°, 45°, 85°, All]
    data:
      Baseline:
        - [0.0, 0.0, 10.0, 3.3]
        - [0.0, 0.0, 6.0, 2.0]
        - [0.0, 0.0, 0.0, 0.0]
        - [0.0, 0.0, 0.0, 0.0]
        - [0.0, 0.0, 4.0, 1.3]
      BP-Priming:
        - [2.0, 2.0, 0.0, 1.3]
        - [4.0, 0.0, 0.0, 1.3]
        - [2.0, 2.0, 2.0, 2.0]
        - [2.0, 8.0, 2.0, 4.0]
        - [2.5, 3.0, 1.0, 2.2]
  "6.3":
    title: True-Positive Rate by Scenario and Angle
    unit: "%"
    decimals: 1
    rows: [0°, 45°, 85°]
    columns: [easy, decoy, low-contrast, occlusion, challenge]
    data:
      Baseline:
        - [97.5, 82.5, 0.0, 7.5, 0.0]
        - [100.0, 100.0, 0.0, 25.0, 0.0]
        - [92.5, 90.0, 0.0, 55.0, 2.5]
      BP-Priming:
        - [100.0, 92.5, 55.0, 82.5, 0.0]
        - [97.5, 90.0, 50.0, 85.0, 40.0]
        - [45.0, 52.0, 12.5, 12.5, 2.5]
  "6.4":
    title: False-Positive Rate by Scenario and Angle
    unit: "%"
    decimals: 1
    rows: [0°, 45°, 85°]
    columns: [easy, decoy, low-contrast, occlusion, challenge]
    data:
      Baseline:
        - [0.0, 0.0, 0.0, 0.0, 0.0]
        - [0.0, 0.0, 0.0, 0.0, 0.0]
        - [2.5, 7.5, 7.5, 2.5, 0.0]
      BP-Priming:
        - [0.0, 5.0, 5.0, 2.5, 0.0]
        - [2.5, 0.0, 2.5, 7.5, 2.5]
        - [0.0, 0.0, 0.0, 2.5, 2.5]
  "6.5":
    title: Average Translation Error by Scenario and Angle
    unit: m
    decimals: 3
    rows: [0°, 45°, 85°]
    columns: [easy, decoy, low-contrast, occlusion, challenge]
    data:
      Baseline:
        - [0.034, 0.040, NA, 0.057, NA]
        - [0.023, 0.016, NA, 0.062, NA]
        - [0.020, 0.032, NA, 0.021, 0.051]
      BP-Priming:
        - [0.026, 0.028, 0.081, 0.056, NA]
        - [0.038, 0.037, 0.064, 0.070, 0.079]
        - [0.030, 0.030, 0.052, 0.010, 0.018]
  "6.6":
    title: Average Rotation Error by Scenario and Angle
    unit: "°"
    decimals: 2
    rows: [0°, 45°, 85°]
    columns: [easy, decoy, low-contrast, occlusion, challenge]
    data:
      Baseline:
        - [10.83, 10.31, NA, 22.75, NA]
        - [5.67, 2.46, NA, 13.92, NA]
        - [5.16, 5.04, NA, 3.15, 15.99]
      BP-Priming:
        - [7.05, 5.73, 7.56, 10.87, NA]
        - [6.88, 7.56, 2.92, 6.59, 15.18]
        - [3.21, 2.81, 1.49, 3.15, 13.64]
  "6.7":
    title: TP and FP Rates by Scenario and Angle for BP-Priming
    unit: "%"
    decimals: 1
    rows: [0° TP, 0° FP, 45° TP, 45° FP, 85° TP, 85° FP]
    columns: [easy, decoy, low-contrast, occlusion, challenge]
    data:
      BP-Priming:
        - [100.0, 92.5, 55.0, 82.5, 0.0]
        - [0.0, 5.0, 5.0, 2.5, 0.0]
        - [97.5, 90.0, 50.0, 85.0, 40.0]
        - [2.5, 0.0, 2.5, 7.5, 2.5]
        - [45.0, 52.5, 12.5, 12.5, 2.5]
        - [0.0, 0.0, 0.0, 2.5, 2.5]
