//! MTData2 data identifiers (XDI): quantity, coordinate frame and number precision.

/// A 16-bit data identifier: group (bits 15..11), type (7..4), coordinate frame (3..2)
/// and precision (1..0).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct DataId(pub u16);

/// How real numbers are written on the wire (XDI bits 1..0).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Precision {
    /// IEEE single, 4 bytes.
    Float32,
    /// Signed fixed point 12.20, 4 bytes; range [-2048, 2048).
    Fp1220,
    /// Signed fixed point 16.32, 6 bytes (fraction first); range [-32768, 32768).
    Fp1632,
    /// IEEE double, 8 bytes.
    Float64,
}

impl Precision {
    /// Bytes of one number.
    pub const fn size(self) -> usize {
        match self {
            Precision::Float32 | Precision::Fp1220 => 4,
            Precision::Fp1632 => 6,
            Precision::Float64 => 8,
        }
    }

    /// The XDI bits.
    pub const fn bits(self) -> u16 {
        match self {
            Precision::Float32 => 0,
            Precision::Fp1220 => 1,
            Precision::Fp1632 => 2,
            Precision::Float64 => 3,
        }
    }

    /// Name as in the Xsens documentation.
    pub const fn name(self) -> &'static str {
        match self {
            Precision::Float32 => "Float32",
            Precision::Fp1220 => "Fp1220",
            Precision::Fp1632 => "Fp1632",
            Precision::Float64 => "Float64",
        }
    }
}

/// The global frame an orientation or velocity is expressed in (XDI bits 3..2).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum CoordinateFrame {
    /// x east, y north, z up (the default).
    Enu,
    /// x north, y east, z down.
    Ned,
    /// x north, y west, z up.
    Nwu,
}

impl CoordinateFrame {
    /// The XDI bits.
    pub const fn bits(self) -> u16 {
        match self {
            CoordinateFrame::Enu => 0x0,
            CoordinateFrame::Ned => 0x4,
            CoordinateFrame::Nwu => 0x8,
        }
    }

    /// Short name.
    pub const fn name(self) -> &'static str {
        match self {
            CoordinateFrame::Enu => "ENU",
            CoordinateFrame::Ned => "NED",
            CoordinateFrame::Nwu => "NWU",
        }
    }
}

/// The shape of a quantity's data.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Layout {
    /// `n` real numbers at the XDI's precision.
    Reals(usize),
    /// A big-endian unsigned integer of this many bytes.
    Unsigned(usize),
    /// The 12-byte UTC time.
    UtcTime,
    /// The 94-byte GNSS PVT record.
    GnssPvt,
    /// The GNSS satellite information (8 + 4 N bytes).
    GnssSatInfo,
    /// Bytes passed through undecoded (raw sensor words).
    Bytes,
}

macro_rules! quantities {
    ($($(#[$doc:meta])* $name:ident = $id:literal, $text:literal, $layout:expr;)*) => {
        /// The known MTData2 quantities (XDI `id & 0xF8F0`), named as in PROTOCOLS.md §3.
        #[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
        #[non_exhaustive]
        pub enum Quantity {
            $($(#[$doc])* $name,)*
        }

        impl Quantity {
            /// Every known quantity.
            pub const ALL: &'static [Quantity] = &[$(Quantity::$name,)*];

            /// The base identifier (Float32, ENU).
            pub const fn base_id(self) -> u16 {
                match self { $(Quantity::$name => $id,)* }
            }

            /// The name.
            pub const fn name(self) -> &'static str {
                match self { $(Quantity::$name => $text,)* }
            }

            /// The data layout.
            pub const fn layout(self) -> Layout {
                match self { $(Quantity::$name => $layout,)* }
            }

            /// The quantity of a full type (`xdi & 0xF8F0`).
            pub const fn from_type(full_type: u16) -> Option<Quantity> {
                match full_type { $($id => Some(Quantity::$name),)* _ => None }
            }
        }
    };
}

quantities! {
    /// Internal temperature, °C.
    Temperature = 0x0810, "Temperature", Layout::Reals(1);
    /// UTC time of the sample.
    UtcTime = 0x1010, "UtcTime", Layout::UtcTime;
    /// 16-bit packet counter (wraps).
    PacketCounter = 0x1020, "PacketCounter", Layout::Unsigned(2);
    /// Integer time of week, ms.
    Itow = 0x1030, "Itow", Layout::Unsigned(4);
    /// Sample time, 10 kHz ticks.
    SampleTimeFine = 0x1060, "SampleTimeFine", Layout::Unsigned(4);
    /// Sample time, s.
    SampleTimeCoarse = 0x1070, "SampleTimeCoarse", Layout::Unsigned(4);
    /// Frame range (two u16).
    FrameRange = 0x1080, "FrameRange", Layout::Unsigned(4);
    /// 8-bit packet counter.
    PacketCounter8 = 0x1090, "PacketCounter8", Layout::Unsigned(1);
    /// 64-bit sample time, 10 kHz ticks.
    SampleTime64 = 0x10A0, "SampleTime64", Layout::Unsigned(8);
    /// Orientation quaternion q0 (w), q1, q2, q3; rotates sensor vectors into the global frame.
    Quaternion = 0x2010, "Quaternion", Layout::Reals(4);
    /// Rotation matrix entries a..i, column-major R_GS.
    RotationMatrix = 0x2020, "RotationMatrix", Layout::Reals(9);
    /// Roll, pitch, yaw, degrees.
    EulerAngles = 0x2030, "EulerAngles", Layout::Reals(3);
    /// Barometric pressure, Pa.
    BaroPressure = 0x3010, "BaroPressure", Layout::Unsigned(4);
    /// Velocity increment, m/s.
    DeltaV = 0x4010, "DeltaV", Layout::Reals(3);
    /// Calibrated acceleration, m/s², sensor frame.
    Acceleration = 0x4020, "Acceleration", Layout::Reals(3);
    /// Acceleration without gravity, m/s², global frame.
    FreeAcceleration = 0x4030, "FreeAcceleration", Layout::Reals(3);
    /// High-rate acceleration, m/s².
    AccelerationHr = 0x4040, "AccelerationHR", Layout::Reals(3);
    /// Altitude above mean sea level, m (deprecated).
    AltitudeMsl = 0x5010, "AltitudeMsl", Layout::Reals(1);
    /// Altitude above the WGS84 ellipsoid, m.
    AltitudeEllipsoid = 0x5020, "AltitudeEllipsoid", Layout::Reals(1);
    /// ECEF position, m.
    PositionEcef = 0x5030, "PositionEcef", Layout::Reals(3);
    /// Latitude, longitude, degrees.
    LatLon = 0x5040, "LatLon", Layout::Reals(2);
    /// GNSS position/velocity/time record.
    GnssPvtData = 0x7010, "GnssPvtData", Layout::GnssPvt;
    /// GNSS satellite information.
    GnssSatInfo = 0x7020, "GnssSatInfo", Layout::GnssSatInfo;
    /// Calibrated rate of turn, rad/s, sensor frame.
    RateOfTurn = 0x8020, "RateOfTurn", Layout::Reals(3);
    /// Orientation increment quaternion.
    DeltaQ = 0x8030, "DeltaQ", Layout::Reals(4);
    /// High-rate rate of turn, rad/s.
    RateOfTurnHr = 0x8040, "RateOfTurnHR", Layout::Reals(3);
    /// Raw accelerometer, gyroscope, magnetometer and temperature words.
    RawAccGyrMagTemp = 0xA010, "RawAccGyrMagTemp", Layout::Bytes;
    /// Raw gyroscope temperatures.
    RawGyroTemp = 0xA020, "RawGyroTemp", Layout::Bytes;
    /// Magnetic field, arbitrary units normalised to the calibration site, sensor frame.
    MagneticField = 0xC020, "MagneticField", Layout::Reals(3);
    /// Velocity, m/s, global frame.
    VelocityXyz = 0xD010, "VelocityXYZ", Layout::Reals(3);
    /// Status byte.
    StatusByte = 0xE010, "StatusByte", Layout::Unsigned(1);
    /// Status word (bit 0 self test, bit 1 filter valid, bit 2 GNSS fix).
    StatusWord = 0xE020, "StatusWord", Layout::Unsigned(4);
    /// Device identifier.
    DeviceId = 0xE080, "DeviceId", Layout::Unsigned(4);
}

impl Quantity {
    /// Whether the coordinate-frame bits apply (orientation, and velocity as the
    /// vendor's example sets them there too).
    pub const fn has_frame(self) -> bool {
        let group = self.base_id() & 0xF800;
        group == 0x2000 || group == 0xD000 || matches!(self, Quantity::FreeAcceleration)
    }
}

impl DataId {
    /// The identifier of `quantity` in `frame` at `precision` (the bits that do not apply
    /// to the quantity are left zero).
    pub const fn new(quantity: Quantity, frame: CoordinateFrame, precision: Precision) -> DataId {
        let mut id = quantity.base_id();
        if matches!(quantity.layout(), Layout::Reals(_)) {
            id |= precision.bits();
            if quantity.has_frame() {
                id |= frame.bits();
            }
        }
        DataId(id)
    }

    /// The quantity, if known.
    pub const fn quantity(self) -> Option<Quantity> {
        Quantity::from_type(self.0 & 0xF8F0)
    }

    /// The number precision (meaningful for real-valued quantities only).
    pub const fn precision(self) -> Precision {
        match self.0 & 0x3 {
            0 => Precision::Float32,
            1 => Precision::Fp1220,
            2 => Precision::Fp1632,
            _ => Precision::Float64,
        }
    }

    /// The coordinate frame; `None` for the reserved value `0xC`.
    pub const fn frame(self) -> Option<CoordinateFrame> {
        match self.0 & 0xC {
            0x0 => Some(CoordinateFrame::Enu),
            0x4 => Some(CoordinateFrame::Ned),
            0x8 => Some(CoordinateFrame::Nwu),
            _ => None,
        }
    }

    /// Data bytes this identifier must carry, if fixed (`None` for satellite information,
    /// raw words and unknown identifiers).
    pub const fn data_size(self) -> Option<usize> {
        match self.quantity() {
            Some(q) => match q.layout() {
                Layout::Reals(n) => Some(n * self.precision().size()),
                Layout::Unsigned(n) => Some(n),
                Layout::UtcTime => Some(12),
                Layout::GnssPvt => Some(94),
                Layout::GnssSatInfo | Layout::Bytes => None,
            },
            None => None,
        }
    }
}
