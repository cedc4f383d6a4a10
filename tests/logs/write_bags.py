"""Write a memscal recording (CSV) as a ROS 2 bag with rosbags, an independent writer.

usage: write_bags.py REC.csv OUT_DIR {mcap,sqlite3} [--extra]

sensor_msgs/msg/Imu on /imu/data and, when the recording has mx,my,mz, sensor_msgs/msg/MagneticField
on /imu/mag (tesla), each stamped 1.7e9 s plus the sample's t_s. --extra adds a std_msgs/msg/String
topic /status and a second Imu topic /imu/other (for the tests of choosing topics).
"""
import csv
import sys

import numpy as np
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore

BASE_S = 1_700_000_000


def main():
    src, out, storage = sys.argv[1], sys.argv[2], sys.argv[3]
    extra = "--extra" in sys.argv
    ts = get_typestore(Stores.ROS2_HUMBLE)
    T = ts.types
    plugin = StoragePlugin.MCAP if storage == "mcap" else StoragePlugin.SQLITE3
    with open(src) as f:
        rows = list(csv.DictReader(f))
    has_mag = "mx" in rows[0]
    cov = np.zeros(9, dtype=np.float64)
    with Writer(out, version=8, storage_plugin=plugin) as w:
        imu = w.add_connection("/imu/data", "sensor_msgs/msg/Imu", typestore=ts)
        mag = w.add_connection("/imu/mag", "sensor_msgs/msg/MagneticField", typestore=ts) if has_mag else None
        status = w.add_connection("/status", "std_msgs/msg/String", typestore=ts) if extra else None
        other = w.add_connection("/imu/other", "sensor_msgs/msg/Imu", typestore=ts) if extra else None
        for k, r in enumerate(rows):
            t_ns = BASE_S * 1_000_000_000 + round(float(r["t_s"]) * 1e9)
            header = T["std_msgs/msg/Header"](
                stamp=T["builtin_interfaces/msg/Time"](sec=t_ns // 1_000_000_000, nanosec=t_ns % 1_000_000_000),
                frame_id="imu_link",
            )
            v3 = T["geometry_msgs/msg/Vector3"]
            msg = T["sensor_msgs/msg/Imu"](
                header=header,
                orientation=T["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=0.0, w=1.0),
                orientation_covariance=cov,
                angular_velocity=v3(x=float(r["gx"]), y=float(r["gy"]), z=float(r["gz"])),
                angular_velocity_covariance=cov,
                linear_acceleration=v3(x=float(r["ax"]), y=float(r["ay"]), z=float(r["az"])),
                linear_acceleration_covariance=cov,
            )
            # The bag's receive time: a little after the stamp.
            w.write(imu, t_ns + 500_000, ts.serialize_cdr(msg, "sensor_msgs/msg/Imu"))
            if mag is not None and r["mx"] != "":
                m = T["sensor_msgs/msg/MagneticField"](
                    header=header,
                    magnetic_field=v3(x=float(r["mx"]) * 1e-6, y=float(r["my"]) * 1e-6, z=float(r["mz"]) * 1e-6),
                    magnetic_field_covariance=cov,
                )
                w.write(mag, t_ns + 600_000, ts.serialize_cdr(m, "sensor_msgs/msg/MagneticField"))
            if extra and k % 100 == 0:
                w.write(status, t_ns, ts.serialize_cdr(T["std_msgs/msg/String"](data="ok"), "std_msgs/msg/String"))
                w.write(other, t_ns + 1, ts.serialize_cdr(msg, "sensor_msgs/msg/Imu"))


if __name__ == "__main__":
    main()
