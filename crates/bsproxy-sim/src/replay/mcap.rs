//! The part of MCAP (mcap.dev's file format) a replay reads, written to take any file without
//! aborting: record by record from a reader, every length checked against what its file or
//! its enclosing record can still hold before anything is allocated, a chunk at a time in
//! memory (at most [`MAX_CHUNK`]), channels and messages out, the rest skipped by its length.
//! Only uncompressed chunks: what `bsproxy-foxglove --record` writes. A file a crash cut
//! short reads up to its last whole record.

use std::collections::BTreeMap;
use std::io::{Read, Seek, SeekFrom};

/// The eight bytes an MCAP file starts (and, closed cleanly, ends) with.
pub const MAGIC: [u8; 8] = *b"\x89MCAP0\r\n";

/// The largest chunk read into memory: `bsproxy-foxglove` writes 256 KiB ones.
pub const MAX_CHUNK: u64 = 16 << 20;
/// The largest record outside a chunk that is read (a channel, a message); larger ones that a
/// replay does not use are skipped unread.
pub const MAX_RECORD: u64 = 1 << 20;

mod opcode {
    pub const HEADER: u8 = 0x01;
    pub const FOOTER: u8 = 0x02;
    pub const CHANNEL: u8 = 0x04;
    pub const MESSAGE: u8 = 0x05;
    pub const CHUNK: u8 = 0x06;
    pub const DATA_END: u8 = 0x0F;
}

/// What is wrong with a file, and where.
#[derive(Debug, thiserror::Error)]
pub enum McapError {
    /// Reading it failed.
    #[error("reading it failed: {0}")]
    Io(#[from] std::io::Error),
    /// It does not start with MCAP's magic.
    #[error("it does not start as an MCAP file does")]
    NotMcap,
    /// A record is broken.
    #[error("the record at byte {at} (opcode 0x{opcode:02x}): {what}")]
    Record {
        /// Where it starts in the file (inside a chunk: where the chunk starts, plus its
        /// offset in the chunk's records).
        at: u64,
        /// Its opcode.
        opcode: u8,
        /// What is wrong.
        what: String,
    },
}

/// A channel: what its messages are.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Channel {
    /// Its topic, `/foot/left/raw`.
    pub topic: String,
    /// How its messages are encoded, `json`.
    pub message_encoding: String,
    /// What its writer said of it (bsproxy-foxglove: `path`, `addr`).
    pub metadata: BTreeMap<String, String>,
}

/// One message.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Message {
    /// Its channel's id.
    pub channel: u16,
    /// When it was logged, ns.
    pub log_time: u64,
    /// Its bytes.
    pub data: Vec<u8>,
    /// Where its record starts, for errors.
    pub at: u64,
}

/// A bounds-checked reader over one record's content: every take is fallible.
struct Fields<'a> {
    bytes: &'a [u8],
}

impl<'a> Fields<'a> {
    fn take(&mut self, n: u64, what: &str) -> Result<&'a [u8], String> {
        let n = usize::try_from(n).map_err(|_| format!("{what} is {n} bytes"))?;
        if n > self.bytes.len() {
            return Err(format!(
                "{what} declares {n} bytes where {} are left",
                self.bytes.len()
            ));
        }
        let (head, rest) = self.bytes.split_at(n);
        self.bytes = rest;
        Ok(head)
    }

    fn array<const N: usize>(&mut self, what: &str) -> Result<[u8; N], String> {
        let bytes = self.take(N as u64, what)?;
        <[u8; N]>::try_from(bytes).map_err(|_| format!("{what} is cut short"))
    }

    fn u16(&mut self, what: &str) -> Result<u16, String> {
        Ok(u16::from_le_bytes(self.array(what)?))
    }

    fn u32(&mut self, what: &str) -> Result<u32, String> {
        Ok(u32::from_le_bytes(self.array(what)?))
    }

    fn u64(&mut self, what: &str) -> Result<u64, String> {
        Ok(u64::from_le_bytes(self.array(what)?))
    }

    fn string(&mut self, what: &str) -> Result<String, String> {
        let len = self.u32(what)?;
        let bytes = self.take(u64::from(len), what)?;
        String::from_utf8(bytes.to_vec()).map_err(|_| format!("{what} is not UTF-8"))
    }

    fn map(&mut self, what: &str) -> Result<BTreeMap<String, String>, String> {
        let len = self.u32(what)?;
        let mut entries = Fields {
            bytes: self.take(u64::from(len), what)?,
        };
        let mut map = BTreeMap::new();
        while !entries.bytes.is_empty() {
            let key = entries.string(what)?;
            let value = entries.string(what)?;
            map.insert(key, value);
        }
        Ok(map)
    }

    fn rest(self) -> &'a [u8] {
        self.bytes
    }
}

/// The current chunk's records, and where the chunk starts in the file.
#[derive(Debug, Default)]
struct Chunk {
    records: Vec<u8>,
    next: usize,
    at: u64,
}

/// Reads a file's channels and messages in file order.
#[derive(Debug)]
pub struct Reader<R> {
    file: R,
    /// Where the next top-level record starts.
    pos: u64,
    /// The file's length.
    len: u64,
    chunk: Chunk,
    channels: BTreeMap<u16, Channel>,
    done: bool,
}

impl<R: Read + Seek> Reader<R> {
    /// A reader of `file`, from its start: its magic checked.
    pub fn new(mut file: R) -> Result<Reader<R>, McapError> {
        let len = file.seek(SeekFrom::End(0))?;
        file.seek(SeekFrom::Start(0))?;
        let mut magic = [0u8; 8];
        if len < MAGIC.len() as u64 {
            return Err(McapError::NotMcap);
        }
        file.read_exact(&mut magic)?;
        if magic != MAGIC {
            return Err(McapError::NotMcap);
        }
        Ok(Reader {
            file,
            pos: MAGIC.len() as u64,
            len,
            chunk: Chunk::default(),
            channels: BTreeMap::new(),
            done: false,
        })
    }

    /// The channel of `id`, once its record has been read.
    pub fn channel(&self, id: u16) -> Option<&Channel> {
        self.channels.get(&id)
    }

    /// The next message, `None` at the end of the data (a file cut short ends at its last
    /// whole record).
    pub fn next_message(&mut self) -> Result<Option<Message>, McapError> {
        loop {
            if let Some(record) = self.next_in_chunk()? {
                if let Some(message) = self.take(record)? {
                    return Ok(Some(message));
                }
                continue;
            }
            if self.done {
                return Ok(None);
            }
            if let Some(message) = self.next_top_level()? {
                return Ok(Some(message));
            }
        }
    }

    /// The next record of the current chunk, as `(at, opcode, content)`.
    fn next_in_chunk(&mut self) -> Result<Option<(u64, u8, Vec<u8>)>, McapError> {
        let chunk = &mut self.chunk;
        let Some(left) = chunk.records.get(chunk.next..) else {
            return Ok(None);
        };
        if left.is_empty() {
            return Ok(None);
        }
        let at = chunk.at + chunk.next as u64;
        let mut fields = Fields { bytes: left };
        let broken = |opcode: u8, what: String| McapError::Record { at, opcode, what };
        let [opcode] = fields.array::<1>("the opcode").map_err(|w| broken(0, w))?;
        let length = fields
            .u64("the record length")
            .map_err(|w| broken(opcode, w))?;
        let content = fields
            .take(length, "its content")
            .map_err(|w| broken(opcode, w))?
            .to_vec();
        chunk.next = chunk.records.len() - fields.rest().len();
        Ok(Some((at, opcode, content)))
    }

    /// The next top-level record: a chunk is loaded (and `None` returned, its messages to
    /// come), a message returned, a channel kept, anything else skipped.
    fn next_top_level(&mut self) -> Result<Option<Message>, McapError> {
        let at = self.pos;
        let left = self.len - self.pos;
        // Opcode and length, or the end of a file cut short (or its closing magic).
        if left < 9 {
            self.done = true;
            return Ok(None);
        }
        let mut head = [0u8; 9];
        self.file.seek(SeekFrom::Start(at))?;
        self.file.read_exact(&mut head)?;
        let [opcode, length @ ..] = head;
        let length = u64::from_le_bytes(length);
        let broken = |what: String| McapError::Record { at, opcode, what };
        if length > left - 9 {
            if opcode == opcode::CHUNK || opcode == opcode::MESSAGE {
                // The last record a crash cut short: the data ends before it.
                self.done = true;
                return Ok(None);
            }
            return Err(broken(format!(
                "declares {length} bytes where the file holds {}",
                left - 9
            )));
        }
        self.pos = at + 9 + length;
        match opcode {
            opcode::DATA_END | opcode::FOOTER => {
                self.done = true;
                Ok(None)
            }
            opcode::CHUNK => {
                self.load_chunk(at, length)?;
                Ok(None)
            }
            opcode::CHANNEL | opcode::MESSAGE if length <= MAX_RECORD => {
                let content = self.read_content(length)?;
                self.take((at, opcode, content))
            }
            opcode::CHANNEL | opcode::MESSAGE => Err(broken(format!(
                "{length} bytes is more than a channel or a message may be ({MAX_RECORD})"
            ))),
            opcode::HEADER => Ok(None),
            _ => Ok(None),
        }
    }

    fn read_content(&mut self, length: u64) -> Result<Vec<u8>, McapError> {
        let mut content = Vec::new();
        (&mut self.file).take(length).read_to_end(&mut content)?;
        Ok(content)
    }

    fn load_chunk(&mut self, at: u64, length: u64) -> Result<(), McapError> {
        let broken = |what: String| McapError::Record {
            at,
            opcode: opcode::CHUNK,
            what,
        };
        if length > MAX_CHUNK {
            return Err(broken(format!(
                "a chunk of {length} bytes is more than a replay reads ({MAX_CHUNK})"
            )));
        }
        let content = self.read_content(length)?;
        let mut fields = Fields { bytes: &content };
        let read = |fields: &mut Fields<'_>| -> Result<(String, u64), String> {
            fields.u64("message start time")?;
            fields.u64("message end time")?;
            fields.u64("uncompressed size")?;
            fields.u32("uncompressed crc")?;
            let compression = fields.string("compression")?;
            let records = fields.u64("records length")?;
            Ok((compression, records))
        };
        let (compression, records) = read(&mut fields).map_err(broken)?;
        if !compression.is_empty() {
            return Err(broken(format!(
                "its records are compressed ({compression}); a replay reads uncompressed \
                 recordings, as bsproxy-foxglove --record writes them"
            )));
        }
        let records = fields.take(records, "its records").map_err(broken)?;
        let header = content.len() - fields.rest().len() - records.len();
        self.chunk = Chunk {
            records: records.to_vec(),
            next: 0,
            at: at + 9 + header as u64,
        };
        Ok(())
    }

    /// A record's content: a channel kept, a message returned, anything else left.
    fn take(
        &mut self,
        (at, opcode, content): (u64, u8, Vec<u8>),
    ) -> Result<Option<Message>, McapError> {
        let broken = |what: String| McapError::Record { at, opcode, what };
        let mut fields = Fields { bytes: &content };
        match opcode {
            opcode::CHANNEL => {
                let id = fields.u16("the channel id").map_err(broken)?;
                let read = |f: &mut Fields<'_>| -> Result<Channel, String> {
                    f.u16("the schema id")?;
                    Ok(Channel {
                        topic: f.string("the topic")?,
                        message_encoding: f.string("the message encoding")?,
                        metadata: f.map("the metadata")?,
                    })
                };
                let channel = read(&mut fields).map_err(broken)?;
                self.channels.insert(id, channel);
                Ok(None)
            }
            opcode::MESSAGE => {
                let read = |f: &mut Fields<'_>| -> Result<(u16, u64), String> {
                    let channel = f.u16("the channel id")?;
                    f.u32("the sequence")?;
                    let log_time = f.u64("the log time")?;
                    f.u64("the publish time")?;
                    Ok((channel, log_time))
                };
                let (channel, log_time) = read(&mut fields).map_err(broken)?;
                Ok(Some(Message {
                    channel,
                    log_time,
                    data: fields.rest().to_vec(),
                    at,
                }))
            }
            _ => Ok(None),
        }
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::indexing_slicing)]
mod tests {
    use super::*;

    fn record(opcode: u8, content: &[u8]) -> Vec<u8> {
        let mut out = vec![opcode];
        out.extend((content.len() as u64).to_le_bytes());
        out.extend(content);
        out
    }

    fn string(s: &str) -> Vec<u8> {
        let mut out = (s.len() as u32).to_le_bytes().to_vec();
        out.extend(s.as_bytes());
        out
    }

    fn channel(id: u16, topic: &str) -> Vec<u8> {
        let mut c = id.to_le_bytes().to_vec();
        c.extend(0u16.to_le_bytes());
        c.extend(string(topic));
        c.extend(string("json"));
        let mut meta = string("addr");
        meta.extend(string("0x10"));
        c.extend((meta.len() as u32).to_le_bytes());
        c.extend(meta);
        record(opcode::CHANNEL, &c)
    }

    fn message(channel: u16, time: u64, data: &[u8]) -> Vec<u8> {
        let mut m = channel.to_le_bytes().to_vec();
        m.extend(1u32.to_le_bytes());
        m.extend(time.to_le_bytes());
        m.extend(time.to_le_bytes());
        m.extend(data);
        record(opcode::MESSAGE, &m)
    }

    fn chunk(records: &[u8]) -> Vec<u8> {
        let mut c = Vec::new();
        for v in [0u64, 0, records.len() as u64] {
            c.extend(v.to_le_bytes());
        }
        c.extend(0u32.to_le_bytes());
        c.extend(string(""));
        c.extend((records.len() as u64).to_le_bytes());
        c.extend(records);
        record(opcode::CHUNK, &c)
    }

    fn file(records: &[Vec<u8>]) -> Vec<u8> {
        let mut out = MAGIC.to_vec();
        for r in records {
            out.extend(r);
        }
        out
    }

    fn messages(bytes: Vec<u8>) -> Result<Vec<(u16, u64, Vec<u8>)>, McapError> {
        let mut reader = Reader::new(std::io::Cursor::new(bytes))?;
        let mut out = Vec::new();
        while let Some(m) = reader.next_message()? {
            out.push((m.channel, m.log_time, m.data));
        }
        Ok(out)
    }

    #[test]
    fn channels_and_messages_inside_and_outside_chunks() {
        let mut inner = channel(1, "/foot/left/raw");
        inner.extend(message(1, 5, b"{}"));
        let bytes = file(&[
            record(opcode::HEADER, &[0; 8]),
            chunk(&inner),
            message(1, 7, b"[1]"),
            record(opcode::DATA_END, &[0; 4]),
            message(1, 9, b"after the end"),
        ]);
        let mut reader = Reader::new(std::io::Cursor::new(bytes.clone())).unwrap();
        let first = reader.next_message().unwrap().unwrap();
        assert_eq!(reader.channel(1).unwrap().topic, "/foot/left/raw");
        assert_eq!(reader.channel(1).unwrap().metadata["addr"], "0x10");
        assert_eq!((first.log_time, first.data), (5, b"{}".to_vec()));
        assert_eq!(
            messages(bytes).unwrap(),
            [(1, 5, b"{}".to_vec()), (1, 7, b"[1]".to_vec())]
        );
    }

    #[test]
    fn a_length_past_what_is_there_is_an_error_before_anything_is_allocated() {
        // A channel whose topic claims 4 GiB, as the red team's file has it.
        let mut c = 1u16.to_le_bytes().to_vec();
        c.extend(0u16.to_le_bytes());
        c.extend(u32::MAX.to_le_bytes());
        c.extend(b"/foot");
        let err = messages(file(&[record(opcode::CHANNEL, &c)])).unwrap_err();
        assert!(
            err.to_string()
                .contains("the topic declares 4294967295 bytes"),
            "{err}"
        );
        // A record longer than the file.
        let mut lying = record(opcode::CHANNEL, &[0; 4]);
        lying[1..9].copy_from_slice(&u64::MAX.to_le_bytes());
        let err = messages(file(&[lying])).unwrap_err();
        assert!(err.to_string().contains("where the file holds 4"), "{err}");
        // A chunk's records longer than the chunk.
        let mut big = chunk(&message(1, 1, b"x"));
        let records_len = big.len() - message(1, 1, b"x").len() - 8;
        big[records_len..records_len + 8].copy_from_slice(&(1u64 << 40).to_le_bytes());
        let err = messages(file(&[big])).unwrap_err();
        assert!(err.to_string().contains("its records declares"), "{err}");
        assert!(matches!(
            messages(b"not mcap".to_vec()),
            Err(McapError::NotMcap)
        ));
    }

    #[test]
    fn a_file_cut_short_reads_to_its_last_whole_record() {
        let whole = chunk(&message(1, 1, b"a"));
        let mut cut = chunk(&message(1, 2, b"b"));
        cut.truncate(cut.len() - 3);
        let bytes = file(&[channel(1, "/imu/body/raw"), whole, cut]);
        assert_eq!(messages(bytes).unwrap(), [(1, 1, b"a".to_vec())]);
    }

    #[test]
    fn a_compressed_chunk_is_named() {
        let mut c = Vec::new();
        for v in [0u64, 0, 0] {
            c.extend(v.to_le_bytes());
        }
        c.extend(0u32.to_le_bytes());
        c.extend(string("zstd"));
        c.extend(0u64.to_le_bytes());
        let err = messages(file(&[record(opcode::CHUNK, &c)])).unwrap_err();
        assert!(err.to_string().contains("compressed (zstd)"), "{err}");
    }
}
