//! The one macro that writes the wire enumerations: each variant with its byte and its name,
//! `from_byte`, `byte`, `name`, `ALL` in spec order, and `Display` as the name.

/// Defines a `Copy` wire enum. Each variant is `Name = byte => "text"`, in spec order.
macro_rules! wire_enum {
    (
        $(#[$meta:meta])*
        pub enum $name:ident {
            $( $(#[$vmeta:meta])* $variant:ident = $byte:expr => $text:literal, )+
        }
    ) => {
        $(#[$meta])*
        #[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
        #[repr(u8)]
        pub enum $name {
            $( $(#[$vmeta])* $variant = $byte, )+
        }

        impl $name {
            /// Every value, in spec order.
            pub const ALL: &'static [$name] = &[$($name::$variant),+];
            /// The wire bytes of every value, in spec order.
            pub const BYTES: &'static [u8] = &[$($byte),+];

            /// The value for a wire byte, or `None` when the byte names none.
            pub fn from_byte(byte: u8) -> Option<$name> {
                $( if byte == $byte { return Some($name::$variant); } )+
                None
            }

            /// The wire byte.
            pub fn byte(self) -> u8 {
                self as u8
            }

            /// The name used in error texts and logs.
            pub fn name(self) -> &'static str {
                match self {
                    $( $name::$variant => $text, )+
                }
            }
        }

        impl ::std::fmt::Display for $name {
            fn fmt(&self, f: &mut ::std::fmt::Formatter<'_>) -> ::std::fmt::Result {
                f.write_str(self.name())
            }
        }
    };
}

pub(crate) use wire_enum;

/// Lists command bytes for a person: printable ASCII quoted (`'i'`), others in hex (`0xff`).
pub(crate) fn list_bytes(bytes: &[u8], f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
    for (i, &b) in bytes.iter().enumerate() {
        if i > 0 {
            f.write_str(", ")?;
        }
        if b.is_ascii_graphic() {
            write!(f, "'{}'", char::from(b))?;
        } else {
            write!(f, "0x{b:02x}")?;
        }
    }
    Ok(())
}
