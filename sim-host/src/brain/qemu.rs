//! A board's firmware ELF in `qemu-system-arm` ([`Qemu`]), its serial link
//! on a loopback TCP socket.

use crate::brain::{Board, BrainError, Wire};
use objsearch_core::wire::{decode_mcu, FrameDecoder, McuMsg};
use std::io::{Read, Write};
use std::net::{TcpListener, TcpStream};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

/// A board's firmware in `qemu-system-arm -machine <its machine> -icount
/// shift=0`, its link on a loopback TCP socket ([`Board::serial_args`]).
pub struct Qemu {
    child: Child,
    stream: TcpStream,
    /// The log file holding QEMU's stdout and stderr (defmt frames from
    /// semihosting, QEMU's messages).
    pub log: PathBuf,
}

/// `qemu-system-arm` for `board`'s machine with `elf` loaded, counting
/// instructions (`-icount shift=0`) and semihosting on (defmt goes to QEMU's
/// stdout). The caller adds the `-serial` ports ([`Board::serial_args`]).
pub fn qemu_command(board: Board, elf: &Path) -> Command {
    let mut c = Command::new("qemu-system-arm");
    c.args(["-machine", board.qemu_machine()])
        .args(["-nographic", "-monitor", "none"])
        .args(["-icount", "shift=0"])
        .args(["-semihosting-config", "enable=on,target=native"])
        .arg("-kernel")
        .arg(elf);
    c
}

impl Qemu {
    /// Start QEMU with `board`'s machine on `elf`, listening on a free
    /// loopback port, and connect. `timeout` bounds every read (it must
    /// exceed the slowest decision).
    pub fn start(
        board: Board,
        elf: &Path,
        log: &Path,
        timeout: Duration,
    ) -> Result<Self, BrainError> {
        let io = |what: &str, source: std::io::Error| BrainError::Io {
            what: what.to_string(),
            source,
        };
        if !elf.exists() {
            return Err(BrainError::NoElf {
                elf: elf.to_path_buf(),
                board,
            });
        }
        let port = TcpListener::bind("127.0.0.1:0")
            .and_then(|l| l.local_addr())
            .map_err(|e| io("finding a free port", e))?
            .port();
        let logf = std::fs::File::create(log).map_err(|e| io(&log.display().to_string(), e))?;
        let child = qemu_command(board, elf)
            .args(board.serial_args(&format!("tcp:127.0.0.1:{port},server=on,wait=on")))
            .stdin(Stdio::null())
            .stdout(logf.try_clone().map_err(|e| io("log", e))?)
            .stderr(logf)
            .spawn()
            .map_err(|e| {
                io(
                    "starting qemu-system-arm (apt-get install qemu-system-arm)",
                    e,
                )
            })?;
        let t0 = Instant::now();
        let stream = loop {
            match TcpStream::connect(("127.0.0.1", port)) {
                Ok(s) => break s,
                Err(e) if t0.elapsed() > Duration::from_secs(20) => {
                    return Err(io("connecting to QEMU's serial port", e))
                }
                Err(_) => std::thread::sleep(Duration::from_millis(20)),
            }
        };
        stream.set_nodelay(true).map_err(|e| io("nodelay", e))?;
        let mut q = Self {
            child,
            stream,
            log: log.to_path_buf(),
        };
        // The firmware announces itself with one `Ready` once its USART is up;
        // bytes sent before that would be lost.
        q.stream
            .set_read_timeout(Some(Duration::from_secs(30)))
            .map_err(|e| io("timeout", e))?;
        let mut dec = FrameDecoder::<64>::new();
        let mut b = [0u8; 1];
        loop {
            if q.recv(&mut b)? == 0 {
                return Err(BrainError::Silent(q.log.clone()));
            }
            if let Some(Ok(())) = dec.push(b[0]) {
                if decode_mcu(dec.payload()) == Ok(McuMsg::Ready) {
                    break;
                }
            }
        }
        q.stream
            .set_read_timeout(Some(timeout))
            .map_err(|e| io("timeout", e))?;
        Ok(q)
    }

    /// Stop QEMU and return its exit status, if it had exited by itself.
    pub fn stop(mut self) -> Option<std::process::ExitStatus> {
        let exited = self.child.try_wait().ok().flatten();
        let _ = self.child.kill();
        let _ = self.child.wait();
        exited
    }
}

impl Drop for Qemu {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

impl Wire for Qemu {
    fn send(&mut self, bytes: &[u8]) -> Result<(), BrainError> {
        self.stream
            .write_all(bytes)
            .map_err(|source| BrainError::Io {
                what: "writing to QEMU".into(),
                source,
            })
    }

    fn recv(&mut self, buf: &mut [u8]) -> Result<usize, BrainError> {
        match self.stream.read(buf) {
            Ok(0) => Err(BrainError::Closed(self.log.clone())),
            Ok(n) => Ok(n),
            Err(e)
                if e.kind() == std::io::ErrorKind::WouldBlock
                    || e.kind() == std::io::ErrorKind::TimedOut =>
            {
                Ok(0)
            }
            Err(source) => Err(BrainError::Io {
                what: "reading from QEMU".into(),
                source,
            }),
        }
    }
}
