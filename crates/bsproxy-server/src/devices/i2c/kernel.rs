//! The system-call boundary of a Linux I2C adapter: the three ioctls of `/dev/i2c-N`
//! (`I2C_FUNCS`, `I2C_RDWR`, `I2C_SMBUS`, the last after `I2C_SLAVE`), as a trait whose
//! errors are the kernel's errno. The real adapter is [`DevI2c`]; tests replay what named
//! drivers return through the same trait, errno for errno and function bit for function bit
//! (that is a reading of the drivers, not hardware validation).

use std::fs::File;
use std::os::fd::AsRawFd;

/// An errno, as the ioctl returned it.
pub type Errno = i32;

/// What an adapter can do: the `I2C_FUNCS` bits of `<linux/i2c.h>`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Funcs(pub u64);

impl Funcs {
    /// Plain I2C transfers (`I2C_RDWR`), combined with repeated starts.
    pub const I2C: Funcs = Funcs(0x0000_0001);
    /// SMBus quick (a zero-length write).
    pub const SMBUS_QUICK: Funcs = Funcs(0x0001_0000);
    /// SMBus receive byte.
    pub const SMBUS_READ_BYTE: Funcs = Funcs(0x0002_0000);
    /// SMBus send byte.
    pub const SMBUS_WRITE_BYTE: Funcs = Funcs(0x0004_0000);
    /// SMBus read byte data.
    pub const SMBUS_READ_BYTE_DATA: Funcs = Funcs(0x0008_0000);
    /// SMBus write byte data.
    pub const SMBUS_WRITE_BYTE_DATA: Funcs = Funcs(0x0010_0000);
    /// SMBus read word data.
    pub const SMBUS_READ_WORD_DATA: Funcs = Funcs(0x0020_0000);
    /// SMBus write word data.
    pub const SMBUS_WRITE_WORD_DATA: Funcs = Funcs(0x0040_0000);
    /// SMBus read block data (the device says the length).
    pub const SMBUS_READ_BLOCK_DATA: Funcs = Funcs(0x0100_0000);
    /// SMBus write block data.
    pub const SMBUS_WRITE_BLOCK_DATA: Funcs = Funcs(0x0200_0000);
    /// I2C block read (the host says the length).
    pub const SMBUS_READ_I2C_BLOCK: Funcs = Funcs(0x0400_0000);
    /// I2C block write.
    pub const SMBUS_WRITE_I2C_BLOCK: Funcs = Funcs(0x0800_0000);

    /// Whether every bit of `wanted` is set.
    pub fn has(self, wanted: Funcs) -> bool {
        self.0 & wanted.0 == wanted.0
    }

    /// Both sets.
    pub const fn with(self, other: Funcs) -> Funcs {
        Funcs(self.0 | other.0)
    }

    /// The names of the functions set, as i2cdetect -F lists them.
    pub fn names(self) -> Vec<&'static str> {
        [
            (Funcs::I2C, "I2C"),
            (Funcs::SMBUS_QUICK, "SMBus quick"),
            (Funcs::SMBUS_READ_BYTE, "SMBus receive byte"),
            (Funcs::SMBUS_WRITE_BYTE, "SMBus send byte"),
            (Funcs::SMBUS_READ_BYTE_DATA, "SMBus read byte"),
            (Funcs::SMBUS_WRITE_BYTE_DATA, "SMBus write byte"),
            (Funcs::SMBUS_READ_WORD_DATA, "SMBus read word"),
            (Funcs::SMBUS_WRITE_WORD_DATA, "SMBus write word"),
            (Funcs::SMBUS_READ_BLOCK_DATA, "SMBus block read"),
            (Funcs::SMBUS_WRITE_BLOCK_DATA, "SMBus block write"),
            (Funcs::SMBUS_READ_I2C_BLOCK, "I2C block read"),
            (Funcs::SMBUS_WRITE_I2C_BLOCK, "I2C block write"),
        ]
        .into_iter()
        .filter(|(f, _)| self.has(*f))
        .map(|(_, name)| name)
        .collect()
    }
}

/// One message of an `I2C_RDWR` transfer.
#[derive(Debug)]
pub enum Msg<'a> {
    /// Write these bytes.
    Write(&'a [u8]),
    /// Read this many bytes into the buffer.
    Read(&'a mut [u8]),
}

/// One SMBus transfer (`I2C_SMBUS`), the ones bsproxy maps requests onto.
#[derive(Debug)]
pub enum Smbus<'a> {
    /// Quick write: the address and the write bit, nothing else.
    Quick,
    /// Receive one byte.
    ReadByte(&'a mut u8),
    /// Send one byte.
    WriteByte(u8),
    /// Read the byte at a register.
    ReadByteData(u8, &'a mut u8),
    /// Write the byte at a register.
    WriteByteData(u8, u8),
    /// Read the word at a register (low byte first on the wire).
    ReadWordData(u8, &'a mut u16),
    /// Write the word at a register (low byte first on the wire).
    WriteWordData(u8, u16),
    /// Read this many bytes (at most 32) from a register.
    ReadI2cBlock(u8, &'a mut [u8]),
    /// Write these bytes (at most 32) from a register on.
    WriteI2cBlock(u8, &'a [u8]),
}

/// The longest SMBus block.
pub const SMBUS_BLOCK_MAX: usize = 32;

/// A Linux I2C adapter, as its character device answers.
pub trait I2cKernel: Send {
    /// `I2C_FUNCS`.
    fn funcs(&mut self) -> Result<Funcs, Errno>;
    /// `I2C_RDWR`: the messages as one transfer to `addr`, repeated starts between them.
    fn rdwr(&mut self, addr: u8, msgs: &mut [Msg<'_>]) -> Result<(), Errno>;
    /// `I2C_SLAVE` (not forced: an address bound to a kernel driver is `EBUSY`), then
    /// `I2C_SMBUS`.
    fn smbus(&mut self, addr: u8, op: Smbus<'_>) -> Result<(), Errno>;
}

// <linux/i2c-dev.h> and <linux/i2c.h>.
const I2C_SLAVE: libc::c_ulong = 0x0703;
const I2C_FUNCS: libc::c_ulong = 0x0705;
const I2C_RDWR: libc::c_ulong = 0x0707;
const I2C_SMBUS: libc::c_ulong = 0x0720;
const I2C_M_RD: u16 = 0x0001;
const I2C_SMBUS_READ: u8 = 1;
const I2C_SMBUS_WRITE: u8 = 0;
const SIZE_QUICK: u32 = 0;
const SIZE_BYTE: u32 = 1;
const SIZE_BYTE_DATA: u32 = 2;
const SIZE_WORD_DATA: u32 = 3;
const SIZE_I2C_BLOCK_DATA: u32 = 8;
/// The kernel's limit on messages in one `I2C_RDWR`.
const RDWR_MAX_MSGS: usize = 42;

#[repr(C)]
struct RawMsg {
    addr: u16,
    flags: u16,
    len: u16,
    buf: *mut u8,
}

#[repr(C)]
struct RdwrData {
    msgs: *mut RawMsg,
    nmsgs: u32,
}

#[repr(C)]
union SmbusData {
    byte: u8,
    word: u16,
    block: [u8; SMBUS_BLOCK_MAX + 2],
}

#[repr(C)]
struct SmbusIoctl {
    read_write: u8,
    command: u8,
    size: u32,
    data: *mut SmbusData,
}

/// An SMBus block: its length (at most 32), then the bytes.
fn length_first(len: usize, bytes: &[u8]) -> [u8; SMBUS_BLOCK_MAX + 2] {
    let len = len.min(SMBUS_BLOCK_MAX);
    let mut block = [0u8; SMBUS_BLOCK_MAX + 2];
    if let Some(first) = block.first_mut() {
        *first = u8::try_from(len).unwrap_or(0);
    }
    for (out, byte) in block.iter_mut().skip(1).zip(bytes.iter().take(len)) {
        *out = *byte;
    }
    block
}

/// The adapter behind an open `/dev/i2c-N`.
#[derive(Debug)]
pub struct DevI2c {
    file: File,
}

impl DevI2c {
    /// Over a file the policy has checked.
    pub fn new(file: File) -> DevI2c {
        DevI2c { file }
    }

    fn ioctl<T>(&self, request: libc::c_ulong, arg: *mut T) -> Result<libc::c_int, Errno> {
        // SAFETY: every caller passes a request of i2c-dev with the argument type the kernel
        // documents for it, pointing at memory that outlives the call.
        let rc = unsafe { libc::ioctl(self.file.as_raw_fd(), request, arg) };
        if rc < 0 {
            Err(std::io::Error::last_os_error()
                .raw_os_error()
                .unwrap_or(libc::EIO))
        } else {
            Ok(rc)
        }
    }
}

impl I2cKernel for DevI2c {
    fn funcs(&mut self) -> Result<Funcs, Errno> {
        let mut bits: libc::c_ulong = 0;
        self.ioctl(I2C_FUNCS, &mut bits)?;
        // c_ulong is 32 bits on 32-bit ARM robots, 64 here.
        #[allow(clippy::useless_conversion)]
        Ok(Funcs(u64::from(bits)))
    }

    fn rdwr(&mut self, addr: u8, msgs: &mut [Msg<'_>]) -> Result<(), Errno> {
        if msgs.len() > RDWR_MAX_MSGS {
            return Err(libc::EINVAL);
        }
        let mut raw: Vec<RawMsg> = Vec::with_capacity(msgs.len());
        for msg in msgs.iter_mut() {
            let (flags, len, buf) = match msg {
                Msg::Write(data) => (0, data.len(), data.as_ptr().cast_mut()),
                Msg::Read(buf) => (I2C_M_RD, buf.len(), buf.as_mut_ptr()),
            };
            let len = u16::try_from(len).map_err(|_| libc::EINVAL)?;
            raw.push(RawMsg {
                addr: u16::from(addr),
                flags,
                len,
                buf,
            });
        }
        let mut data = RdwrData {
            msgs: raw.as_mut_ptr(),
            nmsgs: u32::try_from(raw.len()).map_err(|_| libc::EINVAL)?,
        };
        // The kernel only reads a write message's buffer, as its flags say.
        self.ioctl(I2C_RDWR, &mut data).map(|_| ())
    }

    fn smbus(&mut self, addr: u8, op: Smbus<'_>) -> Result<(), Errno> {
        // SAFETY: I2C_SLAVE takes the address as an integer argument.
        let rc =
            unsafe { libc::ioctl(self.file.as_raw_fd(), I2C_SLAVE, libc::c_ulong::from(addr)) };
        if rc < 0 {
            return Err(std::io::Error::last_os_error()
                .raw_os_error()
                .unwrap_or(libc::EIO));
        }
        let mut data = SmbusData {
            block: [0; SMBUS_BLOCK_MAX + 2],
        };
        let (read_write, command, size) = smbus_request(&op, &mut data);
        let mut args = SmbusIoctl {
            read_write,
            command,
            size,
            data: if size == SIZE_QUICK {
                std::ptr::null_mut()
            } else {
                &mut data
            },
        };
        self.ioctl(I2C_SMBUS, &mut args)?;
        smbus_answer(op, &data);
        Ok(())
    }
}

/// An SMBus transfer's direction, command byte and size, its data written into `data`.
fn smbus_request(op: &Smbus<'_>, data: &mut SmbusData) -> (u8, u8, u32) {
    match op {
        Smbus::Quick => (I2C_SMBUS_WRITE, 0, SIZE_QUICK),
        Smbus::ReadByte(_) => (I2C_SMBUS_READ, 0, SIZE_BYTE),
        Smbus::WriteByte(b) => (I2C_SMBUS_WRITE, *b, SIZE_BYTE),
        Smbus::ReadByteData(reg, _) => (I2C_SMBUS_READ, *reg, SIZE_BYTE_DATA),
        Smbus::WriteByteData(reg, v) => {
            data.byte = *v;
            (I2C_SMBUS_WRITE, *reg, SIZE_BYTE_DATA)
        }
        Smbus::ReadWordData(reg, _) => (I2C_SMBUS_READ, *reg, SIZE_WORD_DATA),
        Smbus::WriteWordData(reg, v) => {
            data.word = *v;
            (I2C_SMBUS_WRITE, *reg, SIZE_WORD_DATA)
        }
        Smbus::ReadI2cBlock(reg, buf) => {
            data.block = length_first(buf.len(), &[]);
            (I2C_SMBUS_READ, *reg, SIZE_I2C_BLOCK_DATA)
        }
        Smbus::WriteI2cBlock(reg, bytes) => {
            data.block = length_first(bytes.len(), bytes);
            (I2C_SMBUS_WRITE, *reg, SIZE_I2C_BLOCK_DATA)
        }
    }
}

/// What a read transfer brought back, into its caller's place.
fn smbus_answer(op: Smbus<'_>, data: &SmbusData) {
    // SAFETY: the kernel filled the member the transfer's size names.
    unsafe {
        match op {
            Smbus::ReadByte(out) | Smbus::ReadByteData(_, out) => *out = data.byte,
            Smbus::ReadWordData(_, out) => *out = data.word,
            Smbus::ReadI2cBlock(_, buf) => {
                let block = data.block;
                let got = usize::from(block.first().copied().unwrap_or(0));
                for (out, byte) in buf.iter_mut().zip(block.iter().skip(1).take(got)) {
                    *out = *byte;
                }
            }
            Smbus::Quick
            | Smbus::WriteByte(_)
            | Smbus::WriteByteData(..)
            | Smbus::WriteWordData(..)
            | Smbus::WriteI2cBlock(..) => {}
        }
    }
}
