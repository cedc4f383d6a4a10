"""Write a memscal recording (CSV) as an ArduPilot DataFlash log, from the documented layout
(ardupilot.org "Onboard Log Messages", LogStructure.h): A3 95 type, FMT messages first.

usage: write_dataflash.py REC.csv OUT.bin

IMU (TimeUS,I,GyrX..Z,AccX..Z,EG,EA,T,GH,AH,GHz,AHz: QBffffffIIfBBHH), MAG (TimeUS,I,MagX..Z in
milligauss, OfsX..Z, MOX..Z, Health, S: QBhhhhhhhhhBI) when the recording has mx,my,mz, and PARM
(TimeUS,Name,Value: QNf) for INS_ACCOFFS_*. Times are 5 s plus the sample's t_s, in µs.
"""
import csv
import struct
import sys

HEAD = b"\xa3\x95"
SIZES = {"b": 1, "B": 1, "h": 2, "H": 2, "i": 4, "I": 4, "f": 4, "d": 8, "Q": 8, "q": 8, "N": 16, "n": 4, "Z": 64}
PACK = {"N": "16s", "n": "4s", "Z": "64s"}


def fmt_message(ty, name, form, cols):
    length = 3 + sum(SIZES[c] for c in form)
    body = struct.pack("<BB4s16s64s", ty, length, name.encode(), form.encode(), cols.encode())
    return HEAD + bytes([128]) + body


def message(ty, form, *values):
    return HEAD + bytes([ty]) + struct.pack("<" + "".join(PACK.get(c, c) for c in form), *values)


def main():
    src, out = sys.argv[1], sys.argv[2]
    with open(src) as f:
        rows = list(csv.DictReader(f))
    has_mag = "mx" in rows[0]
    imu_form, mag_form = "QBffffffIIfBBHH", "QBhhhhhhhhhBI"
    with open(out, "wb") as o:
        o.write(fmt_message(128, "FMT", "BBnNZ", "Type,Length,Name,Format,Columns"))
        o.write(fmt_message(64, "PARM", "QNf", "TimeUS,Name,Value"))
        o.write(fmt_message(65, "IMU", imu_form, "TimeUS,I,GyrX,GyrY,GyrZ,AccX,AccY,AccZ,EG,EA,T,GH,AH,GHz,AHz"))
        o.write(fmt_message(66, "MAG", mag_form, "TimeUS,I,MagX,MagY,MagZ,OfsX,OfsY,OfsZ,MOX,MOY,MOZ,Health,S"))
        for axis, v in zip("XYZ", (0.01, -0.02, 0.03)):
            o.write(message(64, "QNf", 0, f"INS_ACCOFFS_{axis}".encode(), v))
        for r in rows:
            t_us = 5_000_000 + round(float(r["t_s"]) * 1e6)
            g = [float(r[k]) for k in ("gx", "gy", "gz")]
            a = [float(r[k]) for k in ("ax", "ay", "az")]
            temp = float(r.get("temp_c") or 25.0)
            o.write(message(65, imu_form, t_us, 0, *g, *a, 0, 0, temp, 1, 1, 1000, 1000))
            if has_mag and r["mx"] != "":
                m = [round(float(r[k]) * 10.0) for k in ("mx", "my", "mz")]
                o.write(message(66, mag_form, t_us, 0, *m, 0, 0, 0, 0, 0, 0, 1, t_us // 1000))


if __name__ == "__main__":
    main()
