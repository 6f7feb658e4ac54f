//! The Linux I2C backend at the system-call boundary: each fixture replays what a named
//! driver's source says it returns (its `I2C_FUNCS` bits, its errno for a missing device, its
//! quirks), and the tests show scans, transfers and errors classified right. This is a
//! reading of the drivers (Linux 6.x: i2c-bcm2835, i2c-designware, i2c-i801, i2c-piix4), not
//! hardware validation.

#![allow(clippy::unwrap_used, clippy::indexing_slicing)]

use std::collections::{BTreeSet, HashMap};
use std::sync::{Arc, Mutex};

use bsproxy_proto::device::i2c::BusFault;
use bsproxy_server::devices::i2c::kernel::{Errno, Funcs, I2cKernel, Msg, Smbus};
use bsproxy_server::devices::i2c::linux::LinuxBus;
use bsproxy_server::devices::i2c::{BusError, I2cBus, Probe};
use embedded_hal::i2c::Operation;

/// `I2C_FUNC_SMBUS_EMUL` of `<linux/i2c.h>`: what i2c-core emulates over plain I2C.
const SMBUS_EMUL: Funcs = Funcs(0x0eff_0008);
const BYTE: Funcs = Funcs::SMBUS_READ_BYTE.with(Funcs::SMBUS_WRITE_BYTE);
const BYTE_DATA: Funcs = Funcs::SMBUS_READ_BYTE_DATA.with(Funcs::SMBUS_WRITE_BYTE_DATA);
const WORD_DATA: Funcs = Funcs::SMBUS_READ_WORD_DATA.with(Funcs::SMBUS_WRITE_WORD_DATA);
const BLOCK_DATA: Funcs = Funcs::SMBUS_READ_BLOCK_DATA.with(Funcs::SMBUS_WRITE_BLOCK_DATA);
const I2C_BLOCK: Funcs = Funcs::SMBUS_READ_I2C_BLOCK.with(Funcs::SMBUS_WRITE_I2C_BLOCK);

/// How a driver behaves, as its source says.
#[derive(Clone, Copy)]
struct Driver {
    name: &'static str,
    funcs: Funcs,
    /// The errno of a transfer nobody acknowledges.
    nack: Errno,
    /// Refuses zero-length messages in `I2C_RDWR` (the `I2C_AQ_NO_ZERO_LEN` quirk).
    no_zero_len: bool,
}

/// The Raspberry Pi up to the 4: plain I2C with everything emulated; a NACK is EREMOTEIO
/// ("Remote I/O error").
const BCM2835: Driver = Driver {
    name: "bcm2835 (i2c@7e804000)",
    funcs: Funcs::I2C.with(SMBUS_EMUL),
    nack: libc::EREMOTEIO,
    no_zero_len: false,
};
/// The Raspberry Pi 5 (RP1) and Intel LPSS: plain I2C, no quick command, no zero-length
/// messages; a NACK is EREMOTEIO.
const DESIGNWARE: Driver = Driver {
    name: "Synopsys DesignWare I2C adapter",
    funcs: Funcs::I2C
        .with(BYTE)
        .with(BYTE_DATA)
        .with(WORD_DATA)
        .with(BLOCK_DATA)
        .with(I2C_BLOCK),
    nack: libc::EREMOTEIO,
    no_zero_len: true,
};
/// A PC's Intel SMBus controller: SMBus transfers only; a NACK is ENXIO.
const I801: Driver = Driver {
    name: "SMBus I801 adapter at efa0",
    funcs: Funcs::SMBUS_QUICK
        .with(BYTE)
        .with(BYTE_DATA)
        .with(WORD_DATA)
        .with(BLOCK_DATA)
        .with(I2C_BLOCK),
    nack: libc::ENXIO,
    no_zero_len: false,
};
/// An AMD SMBus controller: SMBus without I2C block transfers; a NACK is ENXIO.
const PIIX4: Driver = Driver {
    name: "SMBus PIIX4 adapter port 0 at 0b00",
    funcs: Funcs::SMBUS_QUICK
        .with(BYTE)
        .with(BYTE_DATA)
        .with(WORD_DATA)
        .with(BLOCK_DATA),
    nack: libc::ENXIO,
    no_zero_len: false,
};

/// Which ioctl served a transfer.
#[derive(Debug, Clone, PartialEq, Eq)]
enum Call {
    Rdwr(u8, usize),
    Quick(u8),
    ReadByte(u8),
    I2cBlockRead(u8, u8, usize),
    Other(u8),
}

/// A bus behind a driver: devices as register files (a write's first byte sets the pointer),
/// addresses a kernel driver holds, and an errno to fail the next transfer with.
struct Replay {
    driver: Driver,
    devices: HashMap<u8, [u8; 256]>,
    busy: BTreeSet<u8>,
    fail_next: Option<Errno>,
    calls: Arc<Mutex<Vec<Call>>>,
}

impl Replay {
    fn new(driver: Driver, at: &[u8]) -> (Replay, Arc<Mutex<Vec<Call>>>) {
        let calls = Arc::new(Mutex::new(Vec::new()));
        let mut devices = HashMap::new();
        for &addr in at {
            let mut regs = [0u8; 256];
            for (i, r) in regs.iter_mut().enumerate() {
                *r = (i as u8).wrapping_add(addr);
            }
            devices.insert(addr, regs);
        }
        let replay = Replay {
            driver,
            devices,
            busy: BTreeSet::new(),
            fail_next: None,
            calls: Arc::clone(&calls),
        };
        (replay, calls)
    }

    fn log(&self, call: Call) {
        self.calls.lock().unwrap().push(call);
    }
}

impl I2cKernel for Replay {
    fn funcs(&mut self) -> Result<Funcs, Errno> {
        Ok(self.driver.funcs)
    }

    fn rdwr(&mut self, addr: u8, msgs: &mut [Msg<'_>]) -> Result<(), Errno> {
        self.log(Call::Rdwr(addr, msgs.len()));
        if !self.driver.funcs.has(Funcs::I2C) {
            return Err(libc::EOPNOTSUPP);
        }
        let zero = msgs.iter().any(|m| match m {
            Msg::Write(d) => d.is_empty(),
            Msg::Read(b) => b.is_empty(),
        });
        if zero && self.driver.no_zero_len {
            return Err(libc::EOPNOTSUPP);
        }
        if let Some(errno) = self.fail_next.take() {
            return Err(errno);
        }
        let nack = self.driver.nack;
        let regs = self.devices.get_mut(&addr).ok_or(nack)?;
        let mut pointer = 0usize;
        for msg in msgs {
            match msg {
                Msg::Write(data) => {
                    if let Some((&p, rest)) = data.split_first() {
                        pointer = usize::from(p);
                        for (i, b) in rest.iter().enumerate() {
                            regs[(pointer + i) % 256] = *b;
                        }
                    }
                }
                Msg::Read(buf) => {
                    for (i, b) in buf.iter_mut().enumerate() {
                        *b = regs[(pointer + i) % 256];
                    }
                }
            }
        }
        Ok(())
    }

    fn smbus(&mut self, addr: u8, op: Smbus<'_>) -> Result<(), Errno> {
        if self.busy.contains(&addr) {
            return Err(libc::EBUSY);
        }
        self.log(match &op {
            Smbus::Quick => Call::Quick(addr),
            Smbus::ReadByte(_) => Call::ReadByte(addr),
            Smbus::ReadI2cBlock(reg, buf) => Call::I2cBlockRead(addr, *reg, buf.len()),
            _ => Call::Other(addr),
        });
        if let Some(errno) = self.fail_next.take() {
            return Err(errno);
        }
        let regs = self.devices.get_mut(&addr).ok_or(self.driver.nack)?;
        match op {
            Smbus::Quick | Smbus::WriteByte(_) => {}
            Smbus::ReadByte(out) => *out = regs[0],
            Smbus::ReadByteData(reg, out) => *out = regs[usize::from(reg)],
            Smbus::WriteByteData(reg, v) => regs[usize::from(reg)] = v,
            Smbus::ReadWordData(reg, out) => {
                let r = usize::from(reg);
                *out = u16::from_le_bytes([regs[r], regs[(r + 1) % 256]]);
            }
            Smbus::WriteWordData(reg, v) => {
                let r = usize::from(reg);
                let [lo, hi] = v.to_le_bytes();
                regs[r] = lo;
                regs[(r + 1) % 256] = hi;
            }
            Smbus::ReadI2cBlock(reg, buf) => {
                for (i, b) in buf.iter_mut().enumerate() {
                    *b = regs[(usize::from(reg) + i) % 256];
                }
            }
            Smbus::WriteI2cBlock(reg, bytes) => {
                for (i, b) in bytes.iter().enumerate() {
                    regs[(usize::from(reg) + i) % 256] = *b;
                }
            }
        }
        Ok(())
    }
}

fn bus(driver: Driver, at: &[u8]) -> (LinuxBus<Replay>, Arc<Mutex<Vec<Call>>>) {
    let (replay, calls) = Replay::new(driver, at);
    (LinuxBus::new(replay, driver.name).unwrap(), calls)
}

/// What a replayed device at `addr` holds from register `from` on: register `i` holds
/// `i + addr`.
fn registers(addr: u8, from: u8) -> [u8; 16] {
    std::array::from_fn(|i| from.wrapping_add(addr).wrapping_add(i as u8))
}

/// A foot's raw readings: write `r`, read 16, one transaction.
fn foot_read(bus: &mut LinuxBus<Replay>, addr: u8) -> Result<[u8; 16], BusError> {
    let mut buf = [0u8; 16];
    bus.transaction(
        addr,
        &mut [Operation::Write(b"r"), Operation::Read(&mut buf)],
    )?;
    Ok(buf)
}

fn scan(bus: &mut LinuxBus<Replay>) -> (Vec<u8>, Vec<u8>) {
    let (mut found, mut busy) = (Vec::new(), Vec::new());
    for addr in 0x08..=0x77u8 {
        match bus.probe(addr).unwrap() {
            Probe::Present => found.push(addr),
            Probe::Busy => busy.push(addr),
            Probe::Absent => {}
        }
    }
    (found, busy)
}

#[test]
fn a_missing_device_is_a_nack_on_every_driver_never_a_broken_link() {
    for driver in [BCM2835, DESIGNWARE, I801] {
        let (mut bus, _) = bus(driver, &[0x10]);
        assert_eq!(
            foot_read(&mut bus, 0x10).ok(),
            Some(registers(0x10, b'r')),
            "{}",
            driver.name
        );
        match foot_read(&mut bus, 0x11) {
            Err(BusError::Fault(BusFault::NoAcknowledge)) => {}
            other => panic!("{}: {other:?}", driver.name),
        }
    }
}

#[test]
fn a_scan_probes_as_i2cdetect_does_and_leaves_busy_addresses_out() {
    let (mut replay, calls) = Replay::new(BCM2835, &[0x10, 0x1E, 0x50, 0x71]);
    // An RTC bound to its kernel driver: "UU" in i2cdetect.
    replay.busy.insert(0x68);
    let mut bus = LinuxBus::new(replay, BCM2835.name).unwrap();
    assert_eq!(scan(&mut bus), (vec![0x10, 0x1E, 0x50, 0x71], vec![0x68]));
    let calls = calls.lock().unwrap();
    // A read byte where a quick write can hurt (EEPROMs at 0x50..0x5F, 0x30..0x37), a quick
    // write elsewhere; never an I2C_RDWR.
    for call in calls.iter() {
        match call {
            Call::ReadByte(a) => assert!((0x30..=0x37).contains(a) || (0x50..=0x5F).contains(a)),
            Call::Quick(a) => assert!(!(0x30..=0x37).contains(a) && !(0x50..=0x5F).contains(a)),
            other => panic!("{other:?}"),
        }
    }
    assert!(calls.contains(&Call::ReadByte(0x50)) && calls.contains(&Call::Quick(0x10)));
}

#[test]
fn without_a_quick_command_every_probe_reads_a_byte() {
    let (mut bus, calls) = bus(DESIGNWARE, &[0x10, 0x50]);
    assert_eq!(scan(&mut bus).0, vec![0x10, 0x50]);
    assert!(calls
        .lock()
        .unwrap()
        .iter()
        .all(|c| matches!(c, Call::ReadByte(_))));
    // And a zero-length write is named as what the adapter cannot do.
    match bus.transaction(0x10, &mut [Operation::Write(&[])]) {
        Err(BusError::Cannot { adapter, what }) => {
            assert_eq!(adapter, DESIGNWARE.name);
            assert_eq!(what, "a zero-length write (SMBus quick)");
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn an_smbus_only_adapter_serves_what_maps_onto_smbus_and_names_the_rest() {
    let (mut bus, calls) = bus(I801, &[0x10]);
    // The foot's write-then-read becomes an I2C block read of register 'r': the same bytes
    // on the wire.
    let readings = foot_read(&mut bus, 0x10).unwrap();
    assert_eq!(readings[0], b'r'.wrapping_add(0x10));
    assert_eq!(
        calls.lock().unwrap().last(),
        Some(&Call::I2cBlockRead(0x10, b'r', 16))
    );
    // Register writes.
    bus.transaction(0x10, &mut [Operation::Write(&[0x20, 0xAB])])
        .unwrap();
    let mut back = [0u8; 1];
    bus.transaction(
        0x10,
        &mut [Operation::Write(&[0x20]), Operation::Read(&mut back)],
    )
    .unwrap();
    assert_eq!(back, [0xAB]);
    // What no SMBus transfer does.
    match bus.transaction(0x10, &mut [Operation::Write(&[0u8; 40])]) {
        Err(BusError::Cannot { what, .. }) => assert_eq!(what, "a write of 40 bytes"),
        other => panic!("{other:?}"),
    }
    // No I2C_RDWR was ever tried on it.
    assert!(!calls
        .lock()
        .unwrap()
        .iter()
        .any(|c| matches!(c, Call::Rdwr(..))));

    let (mut piix4, _) = bus_of(PIIX4);
    match foot_read(&mut piix4, 0x10) {
        Err(BusError::Cannot { adapter, what }) => {
            assert_eq!(adapter, "SMBus PIIX4 adapter port 0 at 0b00");
            assert_eq!(what, "a combined write of 1 then read of 16 bytes");
        }
        other => panic!("{other:?}"),
    }
}

fn bus_of(driver: Driver) -> (LinuxBus<Replay>, Arc<Mutex<Vec<Call>>>) {
    bus(driver, &[0x10])
}

#[test]
fn each_errno_is_classified_as_the_fault_codes_say() {
    let cases = [
        (libc::EAGAIN, "arbitration"),
        (libc::ETIMEDOUT, "timeout"),
        (libc::EIO, "bus"),
        (libc::EPROTO, "bus"),
        (libc::ENODEV, "gone"),
        (libc::ESHUTDOWN, "gone"),
    ];
    for (errno, class) in cases {
        let (mut replay, _) = Replay::new(BCM2835, &[0x10]);
        replay.fail_next = Some(errno);
        let mut bus = LinuxBus::new(replay, BCM2835.name).unwrap();
        let got = match foot_read(&mut bus, 0x10) {
            Err(BusError::Fault(BusFault::ArbitrationLoss)) => "arbitration",
            Err(BusError::Fault(BusFault::Timeout)) => "timeout",
            Err(BusError::Fault(BusFault::Bus)) => "bus",
            Err(BusError::Gone(_)) => "gone",
            other => panic!("errno {errno}: {other:?}"),
        };
        assert_eq!(got, class, "errno {errno}");
        // The adapter still serves the next transfer (only "gone" reopens it, in the actor).
        assert_eq!(foot_read(&mut bus, 0x10).ok(), Some(registers(0x10, b'r')));
    }
}
