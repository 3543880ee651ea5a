//! A minimal client of QEMU's GDB remote stub, for the tests that look at
//! or disturb the emulated chip from outside, as a debugger on a bench
//! does: read a GPIO data register, paint or read RAM, write a
//! fault-injection flag, move the stack pointer.
//!
//! Attaching stops the guest (QEMU pauses the machine when a debugger
//! connects; with `-icount` guest time stops with it), [`Gdb::detach`]
//! lets it run again. Only what the tests use of the protocol is here:
//! `?`, `m`, `M`, `g`, `G`, `Z0`/`z0`, `c`, Ctrl-C and `D`, with
//! acknowledgements, no extensions.

use std::io::{ErrorKind, Read, Write};
use std::os::unix::net::UnixStream;
use std::path::Path;
use std::time::Duration;

use anyhow::{bail, ensure, Context, Result};

/// How long one packet exchange may take.
const TIMEOUT: Duration = Duration::from_secs(10);

/// Largest memory transfer per packet: QEMU's packet buffer holds a few
/// KiB of hex.
const CHUNK: usize = 1024;

/// The stack pointer's index among the registers of a `g` packet (ARM:
/// r0..r12, sp, lr, pc, each 4 bytes, little-endian).
const SP: usize = 13;
/// The program counter's index.
const PC: usize = 15;

/// A debugger session on a stopped guest.
pub struct Gdb {
    stream: UnixStream,
}

impl Gdb {
    /// Connects to the stub listening on the Unix socket `path` (QEMU's
    /// `-chardev socket,path=...,server=on,wait=off -gdb chardev:ID`),
    /// which stops the guest, and checks that the stub answers.
    pub fn attach(path: &Path) -> Result<Self> {
        let stream = UnixStream::connect(path)
            .with_context(|| format!("connecting to the GDB stub at {}", path.display()))?;
        stream.set_read_timeout(Some(TIMEOUT))?;
        let mut gdb = Gdb { stream };
        let stop = gdb.exchange("?")?;
        ensure!(
            stop.starts_with('T') || stop.starts_with('S'),
            "the GDB stub answered `?` with {stop:?}"
        );
        Ok(gdb)
    }

    /// Reads `len` bytes of guest memory (RAM, flash or device registers)
    /// at `address`.
    pub fn read(&mut self, address: u32, len: usize) -> Result<Vec<u8>> {
        let mut out = Vec::with_capacity(len);
        while out.len() < len {
            let at = address + u32::try_from(out.len())?;
            let n = CHUNK.min(len - out.len());
            let reply = self.exchange(&format!("m{at:x},{n:x}"))?;
            let bytes = unhex(&reply).with_context(|| format!("reading {n} bytes at {at:#x}"))?;
            ensure!(
                bytes.len() == n,
                "read {} of {n} bytes at {at:#x}",
                bytes.len()
            );
            out.extend(bytes);
        }
        Ok(out)
    }

    /// Reads the 32-bit little-endian word at `address`.
    pub fn read_u32(&mut self, address: u32) -> Result<u32> {
        let bytes = self.read(address, 4)?;
        Ok(u32::from_le_bytes([bytes[0], bytes[1], bytes[2], bytes[3]]))
    }

    /// Writes `bytes` to guest RAM at `address`. QEMU's stub writes RAM
    /// and flash, not device registers.
    pub fn write(&mut self, address: u32, bytes: &[u8]) -> Result<()> {
        for (i, chunk) in bytes.chunks(CHUNK).enumerate() {
            let at = address + u32::try_from(i * CHUNK)?;
            let reply = self.exchange(&format!("M{at:x},{:x}:{}", chunk.len(), hex(chunk)))?;
            ensure!(
                reply == "OK",
                "writing {} bytes at {at:#x}: {reply:?}",
                chunk.len()
            );
        }
        Ok(())
    }

    /// Writes the 32-bit little-endian word `value` at `address`.
    pub fn write_u32(&mut self, address: u32, value: u32) -> Result<()> {
        self.write(address, &value.to_le_bytes())
    }

    /// The stack pointer the guest stopped with.
    pub fn sp(&mut self) -> Result<u32> {
        self.register(SP)
    }

    /// Sets the stack pointer the guest resumes with.
    pub fn set_sp(&mut self, sp: u32) -> Result<()> {
        self.set_register(SP, sp)
    }

    /// The address of the instruction the guest stopped before.
    pub fn pc(&mut self) -> Result<u32> {
        self.register(PC)
    }

    /// Sets the address the guest resumes at (without the Thumb bit).
    pub fn set_pc(&mut self, pc: u32) -> Result<()> {
        self.set_register(PC, pc)
    }

    /// Stops the guest before it executes the Thumb instruction at
    /// `address`, from the next [`Gdb::resume`] on.
    pub fn insert_breakpoint(&mut self, address: u32) -> Result<()> {
        let reply = self.exchange(&format!("Z0,{address:x},2"))?;
        ensure!(
            reply == "OK",
            "setting a breakpoint at {address:#x}: {reply:?}"
        );
        Ok(())
    }

    /// Removes the breakpoint at `address`.
    pub fn remove_breakpoint(&mut self, address: u32) -> Result<()> {
        let reply = self.exchange(&format!("z0,{address:x},2"))?;
        ensure!(
            reply == "OK",
            "removing the breakpoint at {address:#x}: {reply:?}"
        );
        Ok(())
    }

    /// Lets the guest run, staying attached; [`Gdb::wait_stop`] or
    /// [`Gdb::interrupt`] stops it again.
    pub fn resume(&mut self) -> Result<()> {
        self.send_packet("c")
    }

    /// Waits up to `timeout` for the guest to stop (a breakpoint): its
    /// stop reply, or `None` if it still runs.
    pub fn wait_stop(&mut self, timeout: Duration) -> Result<Option<String>> {
        self.stream.set_read_timeout(Some(timeout))?;
        let mut first = [0u8];
        let got = self.stream.read(&mut first);
        self.stream.set_read_timeout(Some(TIMEOUT))?;
        match got {
            Ok(1) => {}
            Ok(_) => bail!("the GDB stub closed the connection"),
            Err(e) if matches!(e.kind(), ErrorKind::WouldBlock | ErrorKind::TimedOut) => {
                return Ok(None)
            }
            Err(e) => return Err(e).context("reading from the GDB stub"),
        }
        let reply = self.packet_after(first[0])?;
        self.stream.write_all(b"+")?;
        Ok(Some(reply))
    }

    /// Stops the running guest (GDB's Ctrl-C) and returns its stop reply.
    pub fn interrupt(&mut self) -> Result<String> {
        self.stream.write_all(&[0x03])?;
        match self.wait_stop(TIMEOUT)? {
            Some(stop) => Ok(stop),
            None => bail!("the guest did not stop on an interrupt"),
        }
    }

    fn register(&mut self, index: usize) -> Result<u32> {
        let regs = self.registers()?;
        Ok(u32::from_le_bytes(
            regs[index * 4..index * 4 + 4].try_into()?,
        ))
    }

    fn set_register(&mut self, index: usize, value: u32) -> Result<()> {
        let mut regs = self.registers()?;
        regs[index * 4..index * 4 + 4].copy_from_slice(&value.to_le_bytes());
        let reply = self.exchange(&format!("G{}", hex(&regs)))?;
        ensure!(reply == "OK", "writing the registers: {reply:?}");
        Ok(())
    }

    /// Lets the guest run on and ends the session.
    ///
    /// The stub lets the guest go as it takes the `D`, so a guest that
    /// ends QEMU at once (a fault that stops the machine, as the tests
    /// provoke) may close the connection before the reply or before its
    /// acknowledgement. The connection closing after the `D` is therefore
    /// no failure here: whoever detaches checks what the guest did next.
    pub fn detach(mut self) -> Result<()> {
        self.send_packet("D")?;
        let reply = match self.packet() {
            Ok(reply) => reply,
            Err(e) if closed(&e) => return Ok(()),
            Err(e) => return Err(e),
        };
        ensure!(reply == "OK", "detaching: {reply:?}");
        match self.stream.write_all(b"+") {
            Err(e) if !is_closed(e.kind()) => Err(e).context("acknowledging the detach"),
            _ => Ok(()),
        }
    }

    /// Every register of a `g` packet, as raw bytes.
    fn registers(&mut self) -> Result<Vec<u8>> {
        let reply = self.exchange("g")?;
        let regs = unhex(&reply).context("reading the registers")?;
        ensure!(
            regs.len() >= 16 * 4,
            "only {} bytes of registers",
            regs.len()
        );
        Ok(regs)
    }

    /// Sends one packet and returns the stub's reply packet's payload.
    fn exchange(&mut self, payload: &str) -> Result<String> {
        self.send_packet(payload)?;
        let reply = loop {
            let reply = self.packet()?;
            self.stream.write_all(b"+")?;
            // QEMU also reports the stop that attaching caused on its own,
            // so a stop reply may come before the answer to any request;
            // no other answer starts with `T` or `S` (hex, `OK`, `Exx`).
            if payload == "?" || !(reply.starts_with('T') || reply.starts_with('S')) {
                break reply;
            }
        };
        if reply.starts_with('E') && reply.len() == 3 {
            bail!("the GDB stub refused {payload:.20}...: {reply}");
        }
        Ok(reply)
    }

    /// Sends one packet, without waiting for anything.
    fn send_packet(&mut self, payload: &str) -> Result<()> {
        let sum = payload.bytes().fold(0u8, |a, b| a.wrapping_add(b));
        let packet = format!("${payload}#{sum:02x}");
        self.stream
            .write_all(packet.as_bytes())
            .context("writing to the GDB stub")
    }

    /// Reads the next packet, skipping acknowledgements; checks its sum.
    fn packet(&mut self) -> Result<String> {
        let mut byte = [0u8];
        self.stream
            .read_exact(&mut byte)
            .context("reading from the GDB stub")?;
        self.packet_after(byte[0])
    }

    /// [`Gdb::packet`], its first byte already read.
    fn packet_after(&mut self, first: u8) -> Result<String> {
        let mut byte = [first];
        loop {
            match byte[0] {
                b'$' => break,
                b'+' => {}
                b'-' => bail!("the GDB stub asked for a retransmission"),
                other => bail!("unexpected byte {other:#04x} from the GDB stub"),
            }
            self.stream
                .read_exact(&mut byte)
                .context("reading from the GDB stub")?;
        }
        let mut payload = Vec::new();
        loop {
            self.stream.read_exact(&mut byte)?;
            if byte[0] == b'#' {
                break;
            }
            payload.push(byte[0]);
        }
        let mut sum = [0u8; 2];
        self.stream.read_exact(&mut sum)?;
        let expected = u8::from_str_radix(std::str::from_utf8(&sum)?, 16)?;
        let actual = payload.iter().fold(0u8, |a, b| a.wrapping_add(*b));
        ensure!(expected == actual, "GDB packet with a bad checksum");
        Ok(String::from_utf8(payload)?)
    }
}

/// Whether `e` is the stub's connection closing.
fn closed(e: &anyhow::Error) -> bool {
    e.chain()
        .filter_map(|c| c.downcast_ref::<std::io::Error>())
        .any(|io| is_closed(io.kind()))
}

fn is_closed(kind: ErrorKind) -> bool {
    matches!(
        kind,
        ErrorKind::UnexpectedEof | ErrorKind::BrokenPipe | ErrorKind::ConnectionReset
    )
}

fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

fn unhex(text: &str) -> Result<Vec<u8>> {
    ensure!(text.len() % 2 == 0, "odd hex reply {text:.20}");
    (0..text.len())
        .step_by(2)
        .map(|i| u8::from_str_radix(&text[i..i + 2], 16).context("bad hex from the GDB stub"))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hex_round_trips() {
        let bytes = [0x00, 0x7f, 0xa5, 0xff];
        assert_eq!(hex(&bytes), "007fa5ff");
        assert_eq!(unhex("007fa5ff").unwrap(), bytes);
        assert!(unhex("0").is_err());
        assert!(unhex("zz").is_err());
    }
}
