//! Each call is written once and exists twice: blocking (`name`) and started (`_name_async`,
//! which `bsproxy.aio` awaits through its port). `twins!` writes the `#[pymethods]` block from one body per call,
//! a block that makes the call's future (checking its arguments first).

use std::future::Future;
use std::sync::Arc;

use crate::errors::Outcome;

/// The class's mode: how its calls run.
pub trait Driven {
    /// Blocking or asyncio.
    fn mode(&self) -> &crate::drive::Mode;
}

/// Closes a taken handle and waits for the server's answer; a handle still used by calls in
/// flight closes when the last of them ends.
pub fn closing<T, F, Fut>(taken: Option<Arc<T>>, close: F) -> impl Future<Output = Outcome<()>>
where
    F: FnOnce(T) -> Fut,
    Fut: Future<Output = Result<(), bsproxy_client::Error>>,
{
    let last = taken.and_then(|h| Arc::try_unwrap(h).ok());
    async move {
        if let Some(handle) = last {
            close(handle).await?;
        }
        Ok(())
    }
}

/// `impl Class { sig(args with defaults) fn name / _name_async(&self, args) -> Returns { body } … }`
/// (the `sig`, pyo3's signature, is optional), then any other
/// methods of the class, verbatim. `impl Class as device(Handle) { … }` adds what every device
/// has: `close` and `_close_async`, the context manager, `closed` and the repr.
macro_rules! twins {
    (
        impl $ty:ident as device($inner:path) { $($calls:tt)* }
        $($rest:tt)*
    ) => {
        $crate::twins::twins! {
            impl $ty {
                $($calls)*

                /// Closes the device: the server frees its handle and later calls raise
                /// ValueError. Closing twice does nothing.
                fn close / _close_async(&self) -> () {
                    $crate::twins::closing(self.dev.take(), <$inner>::close)
                }
            }

            fn __enter__(slf: pyo3::Py<Self>) -> pyo3::Py<Self> {
                slf
            }

            fn __exit__(
                &self,
                py: pyo3::Python<'_>,
                _kind: &pyo3::Bound<'_, pyo3::PyAny>,
                _value: &pyo3::Bound<'_, pyo3::PyAny>,
                _traceback: &pyo3::Bound<'_, pyo3::PyAny>,
            ) -> pyo3::PyResult<()> {
                self.close(py)
            }

            /// Whether the device has been closed.
            #[getter]
            fn closed(&self) -> bool {
                self.dev.is_closed()
            }

            fn __repr__(&self) -> String {
                self.dev.describe()
            }

            $($rest)*
        }
    };
    (
        impl $ty:ident {
            $(
                $(#[$meta:meta])*
                $(sig($($sig:tt)*))?
                fn $name:ident / $aname:ident (&$self_:ident $(, $arg:ident : $argty:ty)* $(,)?) -> $ret:ty $body:block
            )*
        }
        $($rest:tt)*
    ) => {
        #[pyo3::pymethods]
        impl $ty {
            $(
                $(#[$meta])*
                $(#[pyo3(signature = ($($sig)*))])?
                fn $name(&$self_, py: pyo3::Python<'_> $(, $arg: $argty)*) -> pyo3::PyResult<$ret> {
                    let call = $body;
                    $crate::twins::Driven::mode($self_).wait(py, call)
                }

                $(#[$meta])*
                $(#[pyo3(signature = (port, id, $($sig)*))])?
                fn $aname(
                    &$self_,
                    port: &$crate::port::Port,
                    id: u64
                    $(, $arg: $argty)*
                ) -> pyo3::PyResult<()> {
                    let call = $body;
                    $crate::twins::Driven::mode($self_).start::<$ret, _>(port, id, call)
                }
            )*

            $($rest)*
        }
    };
}

pub(crate) use twins;
