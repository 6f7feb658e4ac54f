//! A 256-byte EEPROM (24C02-style, protocol.md §9): write `[reg, data…]` writes from `reg`; write
//! `[reg]` then read reads from `reg`; the pointer auto-increments and wraps.

use std::time::Instant;

use super::device::{DataNack, SimDevice};

/// The EEPROM's size in bytes.
pub const EEPROM_SIZE: usize = 256;

/// A 256-byte EEPROM, erased to 0xFF.
#[derive(Debug, Clone)]
pub struct Eeprom {
    cells: [u8; EEPROM_SIZE],
    pointer: u8,
}

impl Default for Eeprom {
    fn default() -> Self {
        Eeprom {
            cells: [0xFF; EEPROM_SIZE],
            pointer: 0,
        }
    }
}

impl SimDevice for Eeprom {
    fn write(&mut self, bytes: &[u8], _now: Instant) -> Result<(), DataNack> {
        let Some((&reg, data)) = bytes.split_first() else {
            return Ok(());
        };
        self.pointer = reg;
        for &b in data {
            if let Some(cell) = self.cells.get_mut(usize::from(self.pointer)) {
                *cell = b;
            }
            self.pointer = self.pointer.wrapping_add(1);
        }
        Ok(())
    }

    fn read(&mut self, buf: &mut [u8], _now: Instant) {
        for out in buf {
            *out = self
                .cells
                .get(usize::from(self.pointer))
                .copied()
                .unwrap_or(0xFF);
            self.pointer = self.pointer.wrapping_add(1);
        }
    }
}
