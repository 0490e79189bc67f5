#!/usr/bin/env python3
"""Measure a board's firmware memory from its release ELF and check the budget.

    python3 scripts/memory_budget.py ELF [--board BOARD] [--stack BYTES] [--check memory-budget.md]
    python3 scripts/memory_budget.py --boards

Prints, as markdown: the ELF's sections (llvm-size -A), flash and RAM by
component (llvm-nm symbol sizes, grouped by crate/module), the application
state's parts (the OBJSEARCH_MEMORY symbol the firmware embeds), and totals
against the board's memories. The boards are the folders of
firmware/boards/ (docs/design/boards.md): `--board` names one (default: the
one with `default = true` in its board.toml), whose flash and SRAM are its
memory.x's FLASH and RAM regions. `--boards` lists them, one a line: the
name, the release ELF and the cargo build arguments that make it (the
default board's in target/, every other's in target/<board>/, where the host
looks for it). `--stack` is the stack high-water mark
measured by stack painting under QEMU (`objsearch eval --brain qemu` prints
it; the HIL test records it in target/hil-stats-<board>.json). `--check`
reads the board's budget lines of memory-budget.md ("f405 flash budget: N
B", "f405 RAM budget: N B") and exits 1 if a total exceeds them.
"""
import os, re, struct, subprocess, sys, tomllib

ROOT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..")
BOARDS_DIR = os.path.join(ROOT, "firmware", "boards")
ELF = "thumbv7em-none-eabihf/release/objsearch-firmware"

def memory_regions(script):
    """The regions of a linker script's MEMORY block: {name: (origin, length)}
    (the same syntax firmware/build/boards.rs reads)."""
    text = re.sub(r"/\*.*?\*/", "", script, flags=re.S)
    block = re.search(r"MEMORY\s*\{(.*?)\}", text, flags=re.S)
    if not block:
        raise ValueError("no MEMORY block")
    num = lambda v: int(v[:-1], 0) * {"K": 1024, "M": 1024 * 1024}[v[-1].upper()] \
        if v[-1] in "KkMm" else int(v, 0)
    regions = {}
    for m in re.finditer(r"(\w+)[^:\n]*:\s*ORIGIN\s*=\s*(\w+)\s*,\s*LENGTH\s*=\s*(\w+)", block.group(1)):
        regions[m.group(1)] = (num(m.group(2)), num(m.group(3)))
    return regions

def size_words(n):
    """1048576 -> "1 MiB", 131072 -> "128 KiB"."""
    for unit, scale in (("MiB", 1 << 20), ("KiB", 1 << 10)):
        if n % scale == 0:
            return f"{n // scale} {unit}"
    return f"{n} B"

def boards():
    """Every board folder: {name: (flash base, flash size, SRAM base, SRAM size,
    how the tables name it, whether it is the default)}."""
    out = {}
    for name in sorted(os.listdir(BOARDS_DIR)):
        d = os.path.join(BOARDS_DIR, name)
        if not os.path.isdir(d):
            continue
        for f in ("board.toml", "memory.x", "mod.rs"):
            if not os.path.isfile(os.path.join(d, f)):
                sys.exit(f"{d}: board {name} has no {f}")
        with open(os.path.join(d, "board.toml"), "rb") as f:
            facts = tomllib.load(f)
        with open(os.path.join(d, "memory.x")) as f:
            mem = memory_regions(f.read())
        (fb, fl), (rb, rl) = mem["FLASH"], mem["RAM"]
        note = f"; {facts['memory_note']}" if "memory_note" in facts else ""
        what = f"{facts['title']} ({size_words(fl)} flash, {size_words(rl)} SRAM{note})"
        out[name] = (fb, fl, rb, rl, what, facts.get("default", False))
    return out

def build_line(name, default):
    """`name elf cargo-args...`: where the board's release ELF is built and how."""
    if default:
        return f"{name} target/{ELF}"
    return (f"{name} target/{name}/{ELF} --no-default-features --features "
            f"board-{name},semihosting --target-dir target/{name}")
COMPONENTS = [
    "App (all application state)", "Searcher", "Belief", "Planner", "Clusters", "Grid",
    "Policies (4 methods)", "BBDPS and BBUMS per-cluster arrays", "int8 scratch + accumulators",
    "detection buffer", "frame decoder",
]
GROUPS = [
    ("application state (SERVER, .data)", r"::SERVER(::h[0-9a-f]+)?$"),
    ("embedded weights (4 files)", r"objsearch_firmware::blobs"),
    ("int8 DQN engine", r"objsearch_core::nn::(engine|kernels|layers|demand|reference)"),
    ("perception and belief", r"objsearch_core::(perception|belief)::"),
    ("clusters", r"objsearch_core::map::cluster"),
    ("planning and motion", r"objsearch_core::(map::(planner|grid|bitset|pose)|motion)"),
    ("policies and tensor", r"objsearch_core::policy|objsearch_firmware::policies"),
    ("searcher", r"objsearch_core::searcher"),
    ("protocol and weights parsing", r"objsearch_core::(wire|nn::format|util::crc)|postcard|serde"),
    ("firmware app and server", r"objsearch_firmware::(app|server)"),
    ("board (USART, SysTick, stack), main", r"objsearch_firmware::(board|target)|__cortex_m_rt|Reset|HardFault|SysTick|objsearch_firmware::main"),
    ("libm", r"libm::"),
    ("defmt and semihosting", r"defmt|semihosting|_defmt"),
    ("compiler builtins", r"compiler_builtins|__aeabi|memcpy|memset|memclr|memmove"),
    ("core library", r"^core::|<core::"),
]

def tool(name):
    sysroot = subprocess.check_output(["rustc", "--print", "sysroot"], text=True).strip()
    host = re.search(r"host: (\S+)", subprocess.check_output(["rustc", "-vV"], text=True)).group(1)
    p = os.path.join(sysroot, "lib", "rustlib", host, "bin", name)
    if not os.path.exists(p):
        sys.exit(f"{p}: missing; run `rustup component add llvm-tools`")
    return p

def sections(elf):
    out = subprocess.check_output([tool("llvm-size"), "-A", elf], text=True)
    secs = {}
    for line in out.splitlines():
        m = re.match(r"^(\.\S+)\s+(\d+)\s+(\d+)", line)
        if m:
            secs[m.group(1)] = (int(m.group(2)), int(m.group(3)))
    return secs

def symbols(elf):
    out = subprocess.check_output([tool("llvm-nm"), "-S", "-C", "--size-sort", elf], text=True)
    syms = []
    for line in out.splitlines():
        parts = line.split(None, 3)
        if len(parts) == 4:
            addr, size, kind, name = parts
            syms.append((int(addr, 16), int(size, 16), kind, name))
    return syms

def read_symbol(elf, name, size):
    """Bytes of a symbol, from the ELF's section headers (ELF32 LE)."""
    data = open(elf, "rb").read()
    shoff, = struct.unpack_from("<I", data, 0x20)
    shentsize, shnum = struct.unpack_from("<HH", data, 0x2E)
    addr = next(a for a, s, k, n in symbols(elf) if n == name)
    for i in range(shnum):
        _, typ, _, sh_addr, off, sz = struct.unpack_from("<IIIIII", data, shoff + i * shentsize)
        if typ == 1 and sh_addr <= addr < sh_addr + sz:
            o = off + addr - sh_addr
            return data[o:o + size]
    sys.exit(f"{name}: not in a PROGBITS section")

def main():
    args = sys.argv[1:]
    if not args:
        sys.exit(__doc__)
    BOARDS = boards()
    if args[0] == "--boards":
        for name, b in BOARDS.items():
            print(build_line(name, b[5]))
        return
    elf, stack, check = args[0], None, None
    board = next(n for n, b in BOARDS.items() if b[5])
    if "--board" in args:
        board = args[args.index("--board") + 1]
        if board not in BOARDS:
            sys.exit(f"--board {board}: one of {', '.join(BOARDS)}")
    FLASH_BASE, FLASH, SRAM_BASE, SRAM, what, _ = BOARDS[board]
    if "--stack" in args:
        stack = int(args[args.index("--stack") + 1])
    if "--check" in args:
        check = args[args.index("--check") + 1]
    secs = sections(elf)
    get = lambda s: secs.get(s, (0, 0))[0]
    flash = get(".vector_table") + get(".text") + get(".rodata") + get(".data")
    statics = get(".data") + get(".bss") + get(".uninit")
    print("Sections (`llvm-size -A`):\n\n| section | bytes | in |\n|---|---|---|")
    for s in [".vector_table", ".text", ".rodata", ".data", ".bss", ".uninit"]:
        where = {".data": "flash (image) + SRAM", ".bss": "SRAM", ".uninit": "SRAM"}.get(s, "flash")
        print(f"| {s} | {get(s)} | {where} |")
    # By component: allocated symbols in flash (text/rodata) and RAM (data/bss).
    flash_by, ram_by = {}, {}
    for addr, size, kind, name in symbols(elf):
        group = next((g for g, rx in GROUPS if re.search(rx, name)), "other (anonymous constants, …)")
        if size == 0:
            continue
        if FLASH_BASE <= addr < FLASH_BASE + FLASH:
            flash_by[group] = flash_by.get(group, 0) + size
        elif SRAM_BASE <= addr < SRAM_BASE + SRAM:
            ram_by[group] = ram_by.get(group, 0) + size
    print("\nFlash by component (`llvm-nm -S`, symbol sizes; .data's image counted under RAM):\n")
    print("| component | bytes |\n|---|---|")
    for g, b in sorted(flash_by.items(), key=lambda x: -x[1]):
        print(f"| {g} | {b} |")
    print("\nSRAM statics by symbol group:\n\n| component | bytes |\n|---|---|")
    for g, b in sorted(ram_by.items(), key=lambda x: -x[1]):
        print(f"| {g} | {b} |")
    raw = read_symbol(elf, "OBJSEARCH_MEMORY", 4 * len(COMPONENTS))
    sizes = struct.unpack(f"<{len(COMPONENTS)}I", raw)
    print("\nThe application state's parts (target `size_of`, symbol `OBJSEARCH_MEMORY`):\n")
    print("| part | bytes |\n|---|---|")
    for n, v in zip(COMPONENTS, sizes):
        print(f"| {n} | {v} |")
    free_stack = SRAM - statics
    print(f"\nTotals against {what}:\n")
    print("| | bytes | of | % |\n|---|---|---|---|")
    print(f"| flash (vectors + .text + .rodata + .data image) | {flash} | {FLASH} | {100 * flash / FLASH:.1f} |")
    print(f"| SRAM statics (.data + .bss + .uninit) | {statics} | {SRAM} | {100 * statics / SRAM:.1f} |")
    print(f"| stack space left above the statics | {free_stack} | {SRAM} | {100 * free_stack / SRAM:.1f} |")
    ram = statics
    if stack is not None:
        ram = statics + stack
        print(f"| stack high-water mark (painting, QEMU) | {stack} | {free_stack} | {100 * stack / free_stack:.1f} |")
        print(f"| SRAM used (statics + stack high-water) | {ram} | {SRAM} | {100 * ram / SRAM:.1f} |")
    if check:
        text = open(check).read()
        def budget(kind):
            m = re.search(rf"{board} {kind} budget: (\d+) B", text)
            if not m:
                sys.exit(f"{check}: no line \"{board} {kind} budget: N B\"")
            return int(m.group(1))
        fb, rb = budget("flash"), budget("RAM")
        bad = []
        if flash > fb:
            bad.append(f"flash {flash} B > budget {fb} B")
        if ram > rb:
            bad.append(f"RAM {ram} B > budget {rb} B")
        if stack is None:
            bad.append("no --stack: the RAM total needs the measured stack high-water mark")
        elif stack > free_stack:
            bad.append(f"stack high-water {stack} B > stack space {free_stack} B")
        if bad:
            print(f"\n{board}: BUDGET EXCEEDED: " + "; ".join(bad), file=sys.stderr)
            sys.exit(1)
        print(f"\n{board}: budget ok: flash {flash} ≤ {fb} B, RAM {ram} ≤ {rb} B", file=sys.stderr)

main()
