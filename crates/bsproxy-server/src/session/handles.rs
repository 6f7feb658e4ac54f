//! A connection's handle table (protocol.md §5): handles are per connection, a `u8` from 0, the lowest
//! free number first, reused once closed. Dropping the table (the connection ending, however it
//! ends) releases every device it held.

use std::sync::Arc;

use bsproxy_proto::device::{I2cType, SerialType};
use bsproxy_proto::{DevType, Handle, I2cAddr};

use crate::devices::rcb3::Rcb3Guard;
use crate::devices::{I2cHandle, SerialHandle};

/// What a handle reaches.
#[derive(Debug, Clone)]
pub enum Device {
    /// A bus.
    I2c {
        /// The bus's actor.
        bus: I2cHandle,
        /// What it was opened as.
        t: I2cType,
        /// The address given at open (BrainPack types), `None` for the whole bus (each
        /// request names its address).
        own: Option<I2cAddr>,
    },
    /// A tty.
    Tty {
        /// The tty's actor.
        tty: SerialHandle,
        /// What it was opened as.
        t: SerialType,
        /// The RCB-3's rules, on an RCB-3 handle.
        guard: Option<Arc<Rcb3Guard>>,
    },
}

/// One open handle.
#[derive(Debug, Clone)]
pub struct OpenHandle {
    /// What it was opened as.
    pub dev_type: DevType,
    /// The device it reaches, by its canonical path (the audit trail's name for it).
    pub device_name: Arc<str>,
    /// What it reaches.
    pub device: Device,
}

/// The table.
#[derive(Debug)]
pub struct HandleTable {
    slots: Vec<Option<OpenHandle>>,
    max: usize,
}

impl HandleTable {
    /// An empty table holding at most `max` handles.
    pub fn new(max: usize) -> HandleTable {
        HandleTable {
            slots: Vec::new(),
            max: max.min(usize::from(u8::MAX) + 1),
        }
    }

    /// The limit.
    pub fn max(&self) -> usize {
        self.max
    }

    /// Open handles.
    pub fn len(&self) -> usize {
        self.slots.iter().filter(|s| s.is_some()).count()
    }

    /// Whether none is open.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Stores a handle under the lowest free number, or gives it back if the table is full.
    pub fn insert(&mut self, open: OpenHandle) -> Result<Handle, OpenHandle> {
        let free = self.slots.iter().position(Option::is_none);
        let index = match free {
            Some(i) => i,
            None if self.slots.len() < self.max => {
                self.slots.push(None);
                self.slots.len() - 1
            }
            None => return Err(open),
        };
        let Ok(number) = u8::try_from(index) else {
            return Err(open);
        };
        match self.slots.get_mut(index) {
            Some(slot) => {
                *slot = Some(open);
                Ok(Handle(number))
            }
            None => Err(open),
        }
    }

    /// The handle, if open.
    pub fn get(&self, handle: Handle) -> Option<&OpenHandle> {
        self.slots
            .get(usize::from(handle.0))
            .and_then(Option::as_ref)
    }

    /// Closes a handle, returning what it held.
    pub fn remove(&mut self, handle: Handle) -> Option<OpenHandle> {
        let removed = self
            .slots
            .get_mut(usize::from(handle.0))
            .and_then(Option::take);
        while matches!(self.slots.last(), Some(None)) {
            self.slots.pop();
        }
        removed
    }
}
