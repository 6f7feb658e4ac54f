//! An embedded-hal driver crate, unchanged, on the robot's bus over the network: the eeprom24x
//! driver reads and writes the 24C02 EEPROM at 0x50 through [`RemoteI2c`].
//!
//! ```sh
//! cargo run --release -p bsproxy-server -- --sim &
//! cargo run -p bsproxy-client --example remote_eeprom -- 127.0.0.1:9195
//! ```

use bsproxy_client::{blocking, RemoteI2c};
use eeprom24x::{Eeprom24x, SlaveAddr};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let server = std::env::args()
        .nth(1)
        .or_else(|| std::env::var("BSPROXY_SERVER").ok())
        .unwrap_or_else(|| "127.0.0.1:9195".into());
    let robot = blocking::Client::connect(&server)?;
    let i2c = RemoteI2c::open(&robot, "/dev/i2c-0")?;
    let mut eeprom = Eeprom24x::new_24x02(i2c, SlaveAddr::default());
    let message = b"hello from a laptop";
    // A 24C02 writes at most one 8-byte page at a time.
    const PAGE: usize = 8;
    for (page, chunk) in message.chunks(PAGE).enumerate() {
        let addr = u32::try_from(page * PAGE)?;
        eeprom
            .write_page(addr, chunk)
            .map_err(|e| format!("{e:?}"))?;
    }
    let mut back = [0u8; 19];
    eeprom
        .read_data(0x00, &mut back)
        .map_err(|e| format!("{e:?}"))?;
    println!("EEPROM 0x00: {}", String::from_utf8_lossy(&back));
    Ok(())
}
