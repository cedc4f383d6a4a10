"""Write a memscal recording (CSV) as a ROS 2 or ROS 1 bag with rosbags, an independent writer.

usage: write_bags.py REC.csv OUT {mcap,sqlite3,rosbag1,rosbag1-bz2,rosbag1-lz4} [--extra]

OUT is a bag folder (ROS 2) or a .bag file (ROS 1: chunks uncompressed, bz2 or lz4; ROS 1
serialization, types sensor_msgs/Imu and sensor_msgs/MagneticField, headers with a seq).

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


def open_writer(out, storage):
    """The writer, its type store and how it serializes."""
    if storage.startswith("rosbag1"):
        from rosbags.rosbag1 import Writer as Writer1

        w = Writer1(out)
        kind = storage.partition("-")[2]
        if kind:
            w.set_compression({"bz2": Writer1.CompressionFormat.BZ2, "lz4": Writer1.CompressionFormat.LZ4}[kind])
        ts = get_typestore(Stores.ROS1_NOETIC)
        return w, ts, ts.serialize_ros1
    plugin = StoragePlugin.MCAP if storage == "mcap" else StoragePlugin.SQLITE3
    ts = get_typestore(Stores.ROS2_HUMBLE)
    return Writer(out, version=8, storage_plugin=plugin), ts, ts.serialize_cdr


def main():
    src, out, storage = sys.argv[1], sys.argv[2], sys.argv[3]
    extra = "--extra" in sys.argv
    writer, ts, serialize = open_writer(out, storage)
    T = ts.types
    ros1 = storage.startswith("rosbag1")
    with open(src) as f:
        rows = list(csv.DictReader(f))
    has_mag = "mx" in rows[0]
    cov = np.zeros(9, dtype=np.float64)
    with writer as w:
        imu = w.add_connection("/imu/data", "sensor_msgs/msg/Imu", typestore=ts)
        mag = w.add_connection("/imu/mag", "sensor_msgs/msg/MagneticField", typestore=ts) if has_mag else None
        status = w.add_connection("/status", "std_msgs/msg/String", typestore=ts) if extra else None
        other = w.add_connection("/imu/other", "sensor_msgs/msg/Imu", typestore=ts) if extra else None
        for k, r in enumerate(rows):
            t_ns = BASE_S * 1_000_000_000 + round(float(r["t_s"]) * 1e9)
            sec, nanosec = t_ns // 1_000_000_000, t_ns % 1_000_000_000
            if ros1:
                header = T["std_msgs/msg/Header"](
                    seq=k, stamp=T["builtin_interfaces/msg/Time"](sec=sec, nanosec=nanosec), frame_id="imu_link"
                )
            else:
                header = T["std_msgs/msg/Header"](
                    stamp=T["builtin_interfaces/msg/Time"](sec=sec, nanosec=nanosec), frame_id="imu_link"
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
            w.write(imu, t_ns + 500_000, serialize(msg, "sensor_msgs/msg/Imu"))
            if mag is not None and r["mx"] != "":
                m = T["sensor_msgs/msg/MagneticField"](
                    header=header,
                    magnetic_field=v3(x=float(r["mx"]) * 1e-6, y=float(r["my"]) * 1e-6, z=float(r["mz"]) * 1e-6),
                    magnetic_field_covariance=cov,
                )
                w.write(mag, t_ns + 600_000, serialize(m, "sensor_msgs/msg/MagneticField"))
            if extra and k % 100 == 0:
                w.write(status, t_ns, serialize(T["std_msgs/msg/String"](data="ok"), "std_msgs/msg/String"))
                w.write(other, t_ns + 1, serialize(msg, "sensor_msgs/msg/Imu"))


if __name__ == "__main__":
    main()
