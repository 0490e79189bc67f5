//! The objsearch firmware: the whole search (belief update, visibility,
//! clusters, planning, int8 BBDPS) served over a serial link with the wire
//! protocol of `docs/design/protocol.md`, on the board of the build's feature
//! (`src/board/`, `boards/<board>/`): `board-f405` (STM32F405, Cortex-M4F, USART2; the
//! default) or `board-m7` (a 1 MiB-SRAM Cortex-M7, UART0 of QEMU's
//! `mps2-an500`). This file is the application; it sees the board only
//! through `board::Board` and `board::Parts`.
//!
//! Memory: the application state (`App`, int8 scratch included, see
//! `firmware/src/budget.rs`) is one static in SRAM, built at compile time;
//! the stack takes the rest of SRAM. Logging is defmt over semihosting
//! (QEMU) or RTT (`--no-default-features --features rtt,board-f405`). A
//! panic logs and, under semihosting, exits QEMU with status 1.
//!
//! Run (what `objsearch eval --brain qemu --board f405|m7` does):
//! `qemu-system-arm -machine netduinoplus2 -nographic -icount shift=0
//! -semihosting-config enable=on,target=native -kernel <elf> -serial null
//! -serial tcp:127.0.0.1:PORT,server=on,wait=on` for the f405; for the m7
//! `-machine mps2-an500` and one `-serial tcp:...` (UART0 is the first).
#![cfg_attr(target_os = "none", no_std, no_main)]

#[cfg(not(target_os = "none"))]
fn main() {
    eprintln!(
        "objsearch-firmware runs on the MCU: cargo build -p objsearch-firmware --release --target thumbv7em-none-eabihf \
         (the m7: add --no-default-features --features board-m7,semihosting --target-dir target/m7)"
    );
    std::process::exit(2);
}

#[cfg(target_os = "none")]
mod board;

#[cfg(target_os = "none")]
mod target {
    use crate::board::{self, clock, stack, Parts, Selected};
    use cortex_m_rt::entry;
    use embedded_io::Write;
    use objsearch_firmware::app::BlobStatus;
    use objsearch_firmware::blobs::{NAMES, WEIGHTS};
    use objsearch_firmware::budget::selected::{APP_BYTES, COMPONENTS, SCRATCH_BYTES};
    use objsearch_firmware::{App, Platform, Server};
    use static_cell::ConstStaticCell;

    #[cfg(feature = "rtt")]
    use defmt_rtt as _;
    #[cfg(feature = "semihosting")]
    use defmt_semihosting as _;

    const PLATFORM: Platform = Platform {
        now: clock::now,
        to_instructions: clock::to_instructions,
        stack_used: stack::used,
    };

    /// [`objsearch_firmware::budget::COMPONENTS`]' sizes, read from the
    /// ELF by `scripts/memory-budget.sh`.
    #[used]
    #[no_mangle]
    static OBJSEARCH_MEMORY: [u32; COMPONENTS.len()] = {
        let mut out = [0u32; COMPONENTS.len()];
        let mut i = 0;
        while i < COMPONENTS.len() {
            out[i] = COMPONENTS[i].1 as u32;
            i += 1;
        }
        out
    };

    /// The whole application, built at compile time (`App::new` is a `const
    /// fn`); it lands in .data and is copied from flash at reset. `main`
    /// takes it once.
    static SERVER: ConstStaticCell<Server> = ConstStaticCell::new(Server::new(App::new(PLATFORM)));

    #[entry]
    fn main() -> ! {
        let cp = cortex_m::Peripherals::take().unwrap_or_else(|| halt("peripherals taken"));
        let Parts {
            mut link,
            mut status,
            mut delay,
            calibration,
        } = board::init::<Selected>(cp);
        defmt::info!(
            "objsearch firmware on {=str}: app {=usize} B in SRAM (int8 scratch {=usize} B); clock: {=u64} instructions in {=u64} ticks",
            objsearch_firmware::boards::selected::SPEC.name,
            APP_BYTES,
            SCRATCH_BYTES,
            calibration.instructions,
            calibration.ticks
        );
        let server = SERVER
            .try_take()
            .unwrap_or_else(|| halt("application state taken"));
        // BBDPS runs only if the SMLAD kernels compute what they define.
        let dsp_ok = objsearch_firmware::selftest::dsp_kernels_agree();
        if dsp_ok {
            defmt::info!("SMLAD kernels: self-test passed");
        } else {
            defmt::error!("SMLAD kernels disagree with their definition: BBDPS disabled");
        }
        let loaded = server.app.load_weights(if dsp_ok { &WEIGHTS } else { &[] });
        for (name, s) in NAMES.iter().zip(loaded) {
            match s {
                Some(BlobStatus::Valid(crc)) => {
                    defmt::info!("weights {=str}: valid, crc {=u32:#x}", name, crc)
                }
                Some(BlobStatus::Invalid(e)) => defmt::warn!(
                    "weights {=str}: refused ({}); BBDPS with it answers NoWeights",
                    name,
                    e
                ),
                None => {}
            }
        }
        if cfg!(feature = "boot-panic-test") {
            panic!("boot-panic-test: checking the panic handler");
        }
        if let Some(f) = server.boot_frame() {
            let _ = link.write_all(f);
        }
        defmt::info!(
            "ready; stack used so far {=u32} of {=u32} B",
            stack::used(),
            stack::size()
        );
        loop {
            server.serve(&mut link, &mut status, &mut delay);
            if let Some(code) = server.app.last_error.take() {
                defmt::debug!("answered error {}", code);
            }
        }
    }

    fn halt(why: &str) -> ! {
        defmt::error!("{=str}", why);
        exit_failure()
    }

    fn exit_failure() -> ! {
        #[cfg(feature = "semihosting")]
        semihosting::process::exit(1);
        #[cfg(not(feature = "semihosting"))]
        loop {
            cortex_m::asm::bkpt();
        }
    }

    #[panic_handler]
    fn panic(info: &core::panic::PanicInfo) -> ! {
        defmt::error!("panic: {}", defmt::Display2Format(info));
        exit_failure()
    }

    #[cortex_m_rt::exception]
    unsafe fn HardFault(ef: &cortex_m_rt::ExceptionFrame) -> ! {
        defmt::error!("hard fault at pc {=u32:#x}", ef.pc());
        exit_failure()
    }
}
