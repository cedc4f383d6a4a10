"""imucal's own Ferraris calibration of a session, written as imucal JSON (used by tests/imucal.rs).

usage: ferraris.py SESSION.csv SECTIONS.json RATE_HZ GRAVITY OUT.json
"""
import json
import sys

import pandas as pd
from imucal import FerrarisCalibration, ferraris_regions_from_section_list

session, sections, rate, grav, out = sys.argv[1:6]
data = pd.read_csv(session).set_index("n_samples")
section_list = pd.DataFrame(json.load(open(sections))).T
regions = ferraris_regions_from_section_list(data, section_list)
cal = FerrarisCalibration(grav=float(grav)).compute(
    regions, sampling_rate_hz=float(rate), from_acc_unit="m/s^2", from_gyr_unit="deg/s"
)
cal.to_json_file(out)
