"""Dump a ULog topic's samples as pyulog reads them: the independent reader of the ULog tests.

usage: pyulog_dump.py LOG.ulg TOPIC INSTANCE

One line per message, in log order: time (timestamp_sample, else timestamp, µs), then the
accelerometer and gyroscope (sensor_combined), or x y z and temperature (sensor_accel,
sensor_gyro, sensor_mag), each value as repr of the float32 pyulog holds.
"""
import sys

from pyulog import ULog


def main():
    path, topic, instance = sys.argv[1], sys.argv[2], int(sys.argv[3])
    log = ULog(path, [topic])
    data = [d for d in log.data_list if d.name == topic and d.multi_id == instance]
    if not data:
        sys.exit(f"no {topic} instance {instance} in {path}")
    d = data[0].data
    t = d["timestamp_sample"] if "timestamp_sample" in d else d["timestamp"]
    if topic == "sensor_combined":
        cols = [f"accelerometer_m_s2[{k}]" for k in range(3)] + [f"gyro_rad[{k}]" for k in range(3)]
    else:
        cols = ["x", "y", "z"] + (["temperature"] if "temperature" in d else [])
    for k in range(len(t)):
        print(" ".join([str(int(t[k]))] + [repr(float(d[c][k])) for c in cols]))


if __name__ == "__main__":
    main()
