//! Shared test vocabulary: emulated links, a recording transport.
#![allow(dead_code)]

use std::sync::{Arc, Mutex};
use std::time::Duration;

use sightline_head::TimeBase;
use sightline_ptu::TransportError;
use sightline_ptu::emu::Line;
use sightline_ptu::fault::FaultSpec;
use sightline_ptu::flir::{FlirConfig, FlirEmu, FlirModel, FlirPtu, Framing};
use sightline_ptu::transport::{MemLink, Transport};

pub type FlirLink = MemLink<Line<FlirEmu>>;

/// A D46 emulator with `faults` behind an unpaced in-memory link.
pub fn flir_link(faults: &str, framing: Framing) -> FlirLink {
    let spec = FaultSpec::parse(faults).unwrap();
    MemLink::new(Line::new(
        FlirEmu::with(FlirModel::d46(), framing, &spec),
        0,
    ))
}

/// Every byte written, shared with the test.
pub type Log = Arc<Mutex<Vec<u8>>>;

/// The driver on a D46 emulator with `faults`, plus a handle on the link and the write log.
pub fn flir(faults: &str) -> (FlirPtu<Recording<FlirLink>>, FlirLink, Log) {
    let link = flir_link(faults, Framing::Serial);
    let rec = Recording::new(link.clone());
    let log = rec.log.clone();
    let ptu = FlirPtu::connect(rec, "emu:flir", FlirConfig::default()).unwrap();
    (ptu, link, log)
}

/// A transport that records every byte written.
pub struct Recording<T> {
    pub inner: T,
    pub log: Arc<Mutex<Vec<u8>>>,
}

impl<T> Recording<T> {
    pub fn new(inner: T) -> Recording<T> {
        Recording {
            inner,
            log: Arc::new(Mutex::new(Vec::new())),
        }
    }
}

impl<T: Transport> Transport for Recording<T> {
    fn write_all(&mut self, bytes: &[u8]) -> Result<(), TransportError> {
        self.log.lock().unwrap().extend_from_slice(bytes);
        self.inner.write_all(bytes)
    }
    fn read(&mut self, buf: &mut [u8], timeout: Duration) -> Result<usize, TransportError> {
        self.inner.read(buf, timeout)
    }
    fn discard_input(&mut self) -> Result<(), TransportError> {
        self.inner.discard_input()
    }
    fn now(&self) -> Duration {
        self.inner.now()
    }
    fn time_base(&self) -> TimeBase {
        self.inner.time_base()
    }
    fn byte_time(&self) -> Duration {
        self.inner.byte_time()
    }
}

/// Arc-seconds per position of the D46 (manual: 185.1428) in rad.
pub const D46_RAD: f64 = 185.1428 * std::f64::consts::PI / 648_000.0;
