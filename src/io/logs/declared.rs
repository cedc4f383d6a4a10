//! A topic as a bag declares it (ROS 2 or ROS 1), and the visitor its messages go to.

use super::Carries;

/// The encoding a ROS 1 bag's topics are declared with (ROS 1 serialization).
pub const ROS1_ENCODING: &str = "ros1";

/// A topic as a bag declares it.
#[derive(Clone, Debug, PartialEq)]
pub struct Declared {
    /// Its name.
    pub name: String,
    /// Its type (`sensor_msgs/msg/Imu`).
    pub type_name: String,
    /// Its encoding (`cdr`; `ros1` for a ROS 1 bag's).
    pub encoding: String,
}

impl Declared {
    /// What it carries, when it is a message memscal reads.
    pub fn carries(&self) -> Option<Carries> {
        if self.encoding != "cdr" && self.encoding != ROS1_ENCODING {
            return None;
        }
        match self.type_name.as_str() {
            "sensor_msgs/msg/Imu" | "sensor_msgs/Imu" => Some(Carries::Imu),
            "sensor_msgs/msg/MagneticField" | "sensor_msgs/MagneticField" => Some(Carries::Mag),
            _ => None,
        }
    }
}

/// One message handed to a visitor: its topic, its receive time (ns), its bytes, its number.
pub type OnMessage<'a> = dyn FnMut(&Declared, i64, &[u8], u64) + 'a;
