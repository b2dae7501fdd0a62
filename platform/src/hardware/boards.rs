//! The real rig, board by board: the NI boards through Comedi ([`super::comedi`]) and the DMU on
//! its serial port ([`super::dmu_serial`]), each optional, over an optional simulated rig, so a
//! lab brings its rig up one board at a time (the simulated rig with the real DMU first, then the
//! analogue inputs, then the outputs). What a board provides replaces the simulated rig's value
//! of the same field; with no simulated rig underneath, the boards must provide every field.

use super::comedi::ComediBoards;
use super::comedi::channel_map::ChannelMap;
use super::comedi::device::{DaqDevice, DaqError};
use super::dmu_serial::{SerialDmu, SerialDmuConfig};
use super::{Hardware, HardwareError, RawInputs, RawOutputs, RigDescription, RigKind};
use shared::telemetry::{RigHealth, TruthFrame};
use std::path::Path;
use std::time::Instant;

/// The DAQ device type of a served platform: libcomedi's with the `comedi` feature.
#[cfg(feature = "comedi")]
pub type RealDaq = super::comedi::ffi::ComediDevice;
/// Without the `comedi` feature no board can be opened ([`open_real_daq`] says so); the type is
/// only a placeholder.
#[cfg(not(feature = "comedi"))]
pub type RealDaq = super::comedi::fake::FakeDevice;

/// Opens a Comedi device file with libcomedi, or says the feature is missing.
pub fn open_real_daq(path: &Path) -> Result<RealDaq, DaqError> {
    #[cfg(feature = "comedi")]
    {
        super::comedi::ffi::ComediDevice::open(path)
    }
    #[cfg(not(feature = "comedi"))]
    {
        Err(DaqError {
            errno: 0,
            message: format!(
                "{}: this platform was built without the `comedi` feature (cargo build --release -p platform --features comedi; needs Debian's libcomedi-dev)",
                path.display()
            ),
        })
    }
}

/// The boards a rig is made of.
pub struct BoardRig<D: DaqDevice> {
    base: Option<Box<dyn Hardware + Send>>,
    daq_map: Option<(ChannelMap, String)>,
    daq_open: fn(&Path) -> Result<D, DaqError>,
    daq: Option<ComediBoards<D>>,
    dmu_cfg: Option<SerialDmuConfig>,
    dmu: Option<SerialDmu>,
    period_s: f64,
    /// Rig time without a simulated rig: from activation.
    started: Option<Instant>,
    ticks: u64,
}

impl<D: DaqDevice> BoardRig<D> {
    /// `base`: the simulated rig underneath, if any; `daq`: the channel map (and its file's
    /// name) of the NI boards, opened with `daq_open`; `dmu`: the serial DMU. Nothing is opened
    /// until [`Hardware::open`].
    pub fn new(
        base: Option<Box<dyn Hardware + Send>>,
        daq: Option<(ChannelMap, String)>,
        daq_open: fn(&Path) -> Result<D, DaqError>,
        dmu: Option<SerialDmuConfig>,
        period_s: f64,
    ) -> Result<BoardRig<D>, HardwareError> {
        if base.is_none() && daq.is_none() {
            return Err(HardwareError::Refused(
                "without a simulated rig underneath, the NI boards (a Comedi channel map) must provide the analogue inputs".into(),
            ));
        }
        if base.is_none() && dmu.is_none() {
            return Err(HardwareError::Refused(
                "without a simulated rig underneath, the DMU must come from its serial port".into(),
            ));
        }
        Ok(BoardRig {
            base,
            daq_map: daq,
            daq_open,
            daq: None,
            dmu_cfg: dmu,
            dmu: None,
            period_s,
            started: None,
            ticks: 0,
        })
    }
}

impl<D: DaqDevice> Hardware for BoardRig<D> {
    fn open(&mut self) -> Result<(), HardwareError> {
        if let Some(b) = self.base.as_mut() {
            b.open()?;
        }
        if let Some((map, _)) = &self.daq_map {
            self.daq = None;
            self.daq = Some(ComediBoards::open(map, self.daq_open)?);
        }
        if let Some(cfg) = &self.dmu_cfg
            && self.dmu.is_none()
        {
            self.dmu = Some(SerialDmu::open(cfg)?);
        }
        Ok(())
    }

    fn activate(&mut self) -> Result<(), HardwareError> {
        self.safe()?;
        if let Some(b) = self.base.as_mut() {
            b.activate()?;
        }
        self.started = Some(Instant::now());
        Ok(())
    }

    fn read(&mut self) -> Result<RawInputs, HardwareError> {
        let mut raw = match self.base.as_mut() {
            Some(b) => b.read()?,
            None => RawInputs {
                t_s: self.started.map_or(0.0, |s| s.elapsed().as_secs_f64()),
                sun_v: [0.0; 2],
                sun_present: false,
                gyro_v: [0.0; 3],
                mag_v: [0.0; 3],
                gimbal_angle_v: [0.0; 4],
                gimbal_rate_v: [0.0; 4],
                tach_v: [0.0; 4],
                supply_pressure_v: 0.0,
                regulated_pressure_v: 0.0,
                dmu_frame: [0; super::dmu::DMU_FRAME_LEN],
            },
        };
        if let Some(d) = self.daq.as_mut() {
            d.read_inputs(&mut raw)?;
        }
        if let Some(d) = self.dmu.as_mut() {
            // The newest packet, or the last one again (its unchanged timer tells the
            // calibration it is stale).
            raw.dmu_frame = d.poll().frame;
        }
        self.ticks += 1;
        Ok(raw)
    }

    fn write(&mut self, out: &RawOutputs) -> Result<(), HardwareError> {
        if let Some(d) = self.daq.as_mut() {
            d.write_outputs(out)?;
        }
        if let Some(b) = self.base.as_mut() {
            b.write(out)?;
        }
        Ok(())
    }

    fn safe(&mut self) -> Result<(), HardwareError> {
        let daq = self.daq.as_mut().map_or(Ok(()), |d| d.safe());
        let base = self.base.as_mut().map_or(Ok(()), |b| b.safe());
        daq.and(base)
    }

    fn close(&mut self) {
        let _ = self.safe();
        self.daq = None;
        if let Some(b) = self.base.as_mut() {
            b.close();
        }
    }

    fn truth(&self) -> Option<TruthFrame> {
        // The simulated rig's truth is not the truth once a real board measures instead.
        match (&self.base, &self.daq, &self.dmu) {
            (Some(b), None, None) => b.truth(),
            _ => None,
        }
    }

    fn period_s(&self) -> f64 {
        self.period_s
    }

    fn health(&self) -> RigHealth {
        let mut h = self.base.as_ref().map_or_else(RigHealth::default, |b| b.health());
        if let Some(d) = &self.dmu {
            d.fill_health(&mut h);
        }
        h
    }

    fn describe(&self) -> RigDescription {
        let mut parts = vec![];
        if let Some(b) = &self.base {
            parts.push(b.describe().to_string());
        }
        if let Some((_, name)) = &self.daq_map {
            parts.push(format!("NI boards ({name})"));
        }
        if let Some(c) = &self.dmu_cfg {
            parts.push(format!("DMU on {}", c.port.display()));
        }
        RigDescription { kind: RigKind::Hardware, name: parts.join(" + ") }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::hardware::comedi::fake::FakeDevice;
    use crate::hardware::simulated::{InitialState, SimulatedRig};
    use crate::sim::config::RigConfig;

    fn sim() -> Box<dyn Hardware + Send> {
        Box::new(SimulatedRig::new(&RigConfig::default_rig(), &InitialState::default(), 1).expect("rig"))
    }

    /// The fake boards of the shipped map: two PCI-6023E, one PCI-6703, by device file.
    fn fake_open(path: &Path) -> Result<FakeDevice, DaqError> {
        let map = ChannelMap::default_map().map_err(|e| DaqError { errno: 0, message: e.to_string() })?;
        let spec = map.boards.iter().find(|b| Path::new(&b.device) == path);
        match spec.map(|b| b.board_name.as_str()) {
            Some("pci-6023e") => Ok(FakeDevice::pci_6023e()),
            Some(_) => Ok(FakeDevice::pci_6703()),
            None => Err(DaqError { errno: 2, message: format!("{}: no such device", path.display()) }),
        }
    }

    #[test]
    fn the_simulated_rig_with_the_ni_boards_reads_the_boards_and_drives_both() {
        let map = ChannelMap::default_map().expect("map");
        let mut rig =
            BoardRig::new(Some(sim()), Some((map, "assets/comedi.toml".into())), fake_open, None, 0.005).expect("rig");
        rig.open().expect("open");
        rig.activate().expect("activate");
        let raw = rig.read().expect("read");
        // The fake boards' inputs read 0 counts, the bottom of their ±5 V range: the boards'
        // value, not the simulated gyro's (near 0 V at rest).
        println!("gyro from the boards {:?}, sun {:?}, DMU header {:#04x}", raw.gyro_v, raw.sun_v, raw.dmu_frame[0]);
        assert_eq!(raw.gyro_v, [-5.0; 3]);
        assert_eq!(raw.dmu_frame[0], 0xFF, "the DMU still the simulated rig's");
        let mut out = RawOutputs::safe();
        out.wheel_torque_v = [1.0, -2.5, 0.0, 5.0];
        rig.write(&out).expect("write");
        assert!(rig.truth().is_none(), "no simulated truth once a board measures");
        println!("described: {}", rig.describe());
        assert!(rig.describe().to_string().contains("NI boards"));
    }

    #[test]
    fn boards_alone_must_provide_every_field() {
        let e = BoardRig::<FakeDevice>::new(None, None, fake_open, None, 0.005).err().expect("refused");
        println!("{e}");
        assert!(e.to_string().contains("NI boards"));
        let map = ChannelMap::default_map().expect("map");
        let e = BoardRig::new(None, Some((map, "m".into())), fake_open, None, 0.005).err().expect("refused");
        println!("{e}");
        assert!(e.to_string().contains("DMU"));
    }

    /// The simulated rig with the real DMU on a serial port (an emulated unit on a
    /// pseudo-terminal, below the driver), flown by the flight software: its packets, not the
    /// simulated DMU's, reach the estimator; the ticks between the unit's 60 Hz packets are
    /// counted stale; garbage on the line is counted as resyncs.
    #[test]
    fn the_simulated_rig_with_a_serial_dmu_flies_on_the_units_packets() {
        use crate::executive::Executive;
        use crate::fsw::config::FlightConfig;
        use crate::fsw::flight_software::FlightSoftware;
        use crate::hardware::dmu_serial::emulator::{DmuEmulator, Fault, wait_until};
        use shared::telemetry::LoopTiming;
        use std::time::Duration;
        let period = 1.0 / 60.0;
        let emu = DmuEmulator::start(period, vec![(20, Fault::Garbage(vec![0xFF, 0x01, 0xFF, 0x02]))], false)
            .expect("pseudo-terminal");
        let mut dmu = SerialDmuConfig::parse(SerialDmuConfig::DEFAULT_TOML).expect("dmu_serial.toml");
        dmu.port = emu.port().to_path_buf();
        dmu.frame_period_s = period;
        let rig = BoardRig::<FakeDevice>::new(Some(sim()), None, fake_open, Some(dmu), 0.005).expect("rig");
        let mut flight = FlightConfig::default_flight();
        // The lab's unit streams at 60 Hz: the flight software counts lost packets in its period.
        flight.nominal_rig.dmu.packet_period_s = period;
        let mut ex = Executive::new(rig, FlightSoftware::new(&flight).expect("fsw"), None);
        ex.start().expect("open the rig");
        let mut cmds = vec![];
        let mut max_roll: f64 = 0.0;
        let mut last = None;
        let flew = wait_until(Duration::from_secs(20), || {
            let r = ex.tick_supervised(&mut cmds, LoopTiming::default());
            std::thread::sleep(Duration::from_millis(5));
            max_roll = max_roll.max(r.telemetry.attitude_dmu.euler_rad[0].abs());
            let done = r.telemetry.rig.dmu_resyncs >= 1 && r.telemetry.health.dmu_stale_frames > 50 && max_roll > 0.02;
            last = Some(r.telemetry);
            done
        });
        let t = last.expect("a tick");
        println!(
            "{} ticks: DMU-path roll up to {max_roll:.3} rad (the unit's 0.1 sin t; the simulated rig is level), \
             stale {}, lost {}, bad {}, resyncs {}, bad checksums {}",
            ex.ticks(),
            t.health.dmu_stale_frames,
            t.health.dmu_lost_frames,
            t.health.dmu_bad_frames,
            t.rig.dmu_resyncs,
            t.rig.dmu_bad_checksums
        );
        assert!(flew, "the unit's packets flew, the repeats were counted stale, the garbage resynced");
        assert!(ex.hw.describe().to_string().contains("DMU on"));
    }

    #[cfg(not(feature = "comedi"))]
    #[test]
    fn without_the_feature_a_board_is_refused_with_what_to_do() {
        let map = ChannelMap::default_map().expect("map");
        let mut rig = BoardRig::new(Some(sim()), Some((map, "m".into())), open_real_daq, None, 0.005).expect("rig");
        let e = rig.open().expect_err("no comedi feature");
        println!("{e}");
        assert!(e.to_string().contains("--features comedi"), "{e}");
    }
}
