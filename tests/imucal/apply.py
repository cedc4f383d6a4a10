"""Apply an imucal calibration file with imucal itself and compare with memscal's corrected CSV.

usage: apply.py CAL.json SESSION.csv CORRECTED.csv
SESSION.csv is an imucal session (acc m/s^2, gyr deg/s); CORRECTED.csv is what
`memscal apply CAL.json SESSION.csv --format imucal` wrote (SI units). Prints the largest
differences and exits 1 when they exceed numerical noise.
"""
import json
import sys

import numpy as np
import pandas as pd
from imucal.management import load_calibration_info

cal_path, session, corrected = sys.argv[1:4]
if "_format_version" in json.load(open(cal_path)):
    cal = load_calibration_info(cal_path)
else:
    from imucal.legacy import load_v1_json_files

    cal = load_v1_json_files(cal_path)
data = pd.read_csv(session)
acc = data[["acc_x", "acc_y", "acc_z"]].to_numpy()
gyr = data[["gyr_x", "gyr_y", "gyr_z"]].to_numpy()
acc_cal, gyr_cal = cal.calibrate(acc, gyr, acc_unit=cal.from_acc_unit, gyr_unit=cal.from_gyr_unit)
ours = pd.read_csv(corrected)
acc_ours = ours[["ax", "ay", "az"]].to_numpy()
gyr_ours = np.degrees(ours[["gx", "gy", "gz"]].to_numpy())
da = np.abs(acc_cal - acc_ours).max()
dg = np.abs(gyr_cal - gyr_ours).max()
print(f"rows {len(acc)}: max |accel difference| {da:.3e} m/s^2, max |gyro difference| {dg:.3e} deg/s")
sys.exit(0 if da < 1e-9 and dg < 1e-9 else 1)
