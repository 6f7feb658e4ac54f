//! The blocking facade, for synchronous control loops: the same client and handles, driven by
//! a runtime of their own. Wrap the async API with [`Blocking::run`]; open devices with
//! [`Blocking::open`], which wraps the new handle too.
//!
//! ```no_run
//! use bsproxy_client::blocking;
//! # fn demo() -> Result<(), bsproxy_client::Error> {
//! let robot = blocking::Client::connect("127.0.0.1:9195")?;
//! let foot = robot.open(|c| bsproxy_client::Foot::open(c, "/dev/i2c-0", 0x10))?;
//! loop {
//!     let pressures = foot.run(|f| f.calibrated())?;
//!     # let _ = pressures; break;
//! }
//! # Ok(()) }
//! ```

use std::future::Future;
use std::sync::Arc;

use tokio::runtime::Runtime;

use crate::client::ClientConfig;
use crate::error::Error;

/// A client value (the client or a device handle) usable from synchronous code.
#[derive(Debug)]
pub struct Blocking<T> {
    inner: T,
    runtime: Arc<Runtime>,
}

/// A blocking client.
pub type Client = Blocking<crate::Client>;

impl Blocking<crate::Client> {
    /// Connects with the default timeouts.
    pub fn connect(addr: &str) -> Result<Client, Error> {
        Blocking::connect_with(addr, ClientConfig::default())
    }

    /// Connects with the given timeouts.
    pub fn connect_with(addr: &str, config: ClientConfig) -> Result<Client, Error> {
        // One worker keeps the connection's reader running between calls.
        let runtime = tokio::runtime::Builder::new_multi_thread()
            .worker_threads(1)
            .thread_name("bsproxy-client")
            .enable_all()
            .build()
            .map_err(|e| Error::link(&e))?;
        let inner = runtime.block_on(crate::Client::connect_with(addr.to_string(), config))?;
        Ok(Blocking {
            inner,
            runtime: Arc::new(runtime),
        })
    }
}

impl<T> Blocking<T> {
    /// Runs one async call to completion: `foot.run(|f| f.raw())`.
    pub fn run<'a, F, Fut>(&'a self, call: F) -> Fut::Output
    where
        F: FnOnce(&'a T) -> Fut,
        Fut: Future,
    {
        self.runtime.block_on(call(&self.inner))
    }

    /// Runs a call that opens something, and wraps the result for blocking use too.
    pub fn open<'a, U, F, Fut>(&'a self, call: F) -> Result<Blocking<U>, Error>
    where
        F: FnOnce(&'a T) -> Fut,
        Fut: Future<Output = Result<U, Error>>,
    {
        let inner = self.runtime.block_on(call(&self.inner))?;
        Ok(Blocking {
            inner,
            runtime: Arc::clone(&self.runtime),
        })
    }

    /// The wrapped value.
    pub fn get_ref(&self) -> &T {
        &self.inner
    }

    /// Runs a call that consumes the value (a `close`).
    pub fn finish<F, Fut>(self, call: F) -> Fut::Output
    where
        F: FnOnce(T) -> Fut,
        Fut: Future,
    {
        self.runtime.block_on(call(self.inner))
    }
}
