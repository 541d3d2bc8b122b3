//! A static worst-case stack bound for Cortex-M code, from the linked ELF.
//!
//! For every root function the bound is the deepest path through the call
//! graph of the compiled code, each function counted with its whole frame:
//!
//! - **Frames.** The compiler's own figure where the ELF carries one (the
//!   `.stack_sizes` section that `-Z emit-stack-sizes` makes LLVM write), and
//!   always a figure read from the disassembly: the sum of every instruction
//!   that moves the stack pointer down by a constant (`push`, `vpush`,
//!   `stmdb sp!`, `str … [sp, #-n]!`, `sub sp, #n`). Where both exist the
//!   larger counts and a disagreement is reported. A function that moves the
//!   stack pointer by a register (`sub sp, rN`, `add sp, rN`) and has no
//!   compiler figure has no bound: an error.
//! - **Edges.** Every `bl` and every branch (`b`, `b.w`, `b<cond>`, `cbz`,
//!   `cbnz`) whose target lies in another function: a tail call is counted as
//!   if the caller's frame were still there, which can only over-count.
//! - **Switch tables** stay in their function: Thumb-2's `tbb`/`tbh`, and
//!   Thumb-1's address tables (`adr; ldr rN, [rM, rI]; mov pc, rN`) and
//!   offset tables (`add rN, pc; ldrb|ldrh rN, [rN, #4]; lsls rN, rN, #1;
//!   add pc, rN`), whose entries are read from the code's data up to the
//!   first literal another instruction loads: each entry must lead into the
//!   function, else the jump is refused as indirect.
//! - **Refused:** an indirect call or jump (`blx rN`, `bx rN` but `bx lr`,
//!   any other write of `pc` but a `pop`/`ldm sp!` return), recursion, and a
//!   branch to an address in no function. Each is an error naming the function,
//!   so a bound is never reported for code it does not cover.
//!
//! Interrupts are not part of it: an exception entry stacks 32 bytes (104 with
//! the FPU's lazy state) plus the handler's own use on top of whatever the
//! interrupted code uses.
//!
//! Input: `llvm-objdump -d --no-show-raw-insn` of the ELF (the rustup
//! `llvm-tools` one) and, if present, the raw bytes of its `.stack_sizes`
//! section (`llvm-objcopy --dump-section`).

use anyhow::{anyhow, bail, Context, Result};
use std::collections::{BTreeSet, HashMap};
use std::path::{Path, PathBuf};
use std::process::Command;

/// One function of the disassembly.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Function {
    /// Its symbol, as the disassembly names it.
    pub name: String,
    /// Start address (Thumb bit clear).
    pub start: u32,
    /// First address past its last instruction.
    pub end: u32,
    /// Bytes the stack pointer moves down by constants, summed over the body.
    pub frame_from_code: u32,
    /// The first instruction that moves the stack pointer by a register, if any.
    pub dynamic_sp: Option<String>,
    /// The first instruction that sets the stack pointer from another
    /// register (`mov sp, r7`, `sub sp, r7, #n`: a frame pointer's restore), if any.
    pub sp_from_register: Option<String>,
    /// The first indirect call or jump, if any.
    pub indirect: Option<String>,
    /// The first instruction the disassembler could not decode, if any.
    pub undecoded: Option<String>,
    /// `add sp, rN` with rN loaded from a literal: (literal's address, the instruction).
    sp_by_literal: Vec<(u32, String)>,
    /// `mov pc, rN` with rN loaded from a table at an `adr` address: (table's address, the instruction).
    jump_tables: Vec<(u32, String)>,
    /// `add pc, rN` with rN twice an entry of an offset table: (table's
    /// address, entry bytes, the jump's base address, the instruction).
    offset_tables: Vec<(u32, u32, u32, String)>,
    /// Target addresses of calls and of branches that may leave the function.
    pub targets: Vec<u32>,
}

/// The call graph with a frame per function.
#[derive(Debug)]
pub struct Program {
    functions: Vec<Function>,
    /// The compiler's frame figure by start address.
    compiler: HashMap<u32, u32>,
    /// Refuse a function without a compiler figure that sets the stack
    /// pointer from a register (where every compiled function has a figure,
    /// one without is assembly or a precompiled builtin, or has a frame of
    /// run-time size, which LLVM does not record).
    pub strict: bool,
}

/// The bound of one root.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Bound {
    /// Worst-case stack bytes of the root and everything it calls.
    pub bytes: u32,
    /// The deepest path, root first, each with the frame it contributes.
    pub path: Vec<(String, u32)>,
}

/// How the frames were found, for the report's validity line.
#[derive(Debug, Default, Clone, PartialEq, Eq)]
pub struct FrameSources {
    /// Functions reached from the roots (each once).
    pub reached: usize,
    seen: BTreeSet<usize>,
    /// Of those, with a compiler figure.
    pub from_compiler: usize,
    /// Of those, where the code's figure exceeds the compiler's (the larger counted).
    pub code_above_compiler: Vec<String>,
    /// Of those, where the compiler's figure exceeds the code's (the larger counted).
    pub compiler_above_code: usize,
    /// Of those, without a compiler figure (short names).
    pub without_compiler: Vec<String>,
}

/// Parses one instruction line `  addr:  mnemonic operands [@ comment]`
/// into the address, mnemonic, operands and comment.
fn instruction(line: &str) -> Option<(u32, &str, &str, &str)> {
    let (addr, rest) = line.trim_start().split_once(':')?;
    let addr = u32::from_str_radix(addr, 16).ok()?;
    let (rest, comment) = rest.split_once(" @ ").unwrap_or((rest, ""));
    // Raw bytes (printed for data even with --no-show-raw-insn) end at the first tab.
    let rest = rest.split_once('\t').map_or(rest, |(_, r)| r).trim();
    let (mnemonic, operands) = rest.split_once(char::is_whitespace).unwrap_or((rest, ""));
    Some((addr, mnemonic, operands.trim(), comment.trim()))
}

/// The registers an instruction may write, for tracking which hold a
/// literal: its first operand (but for stores, compares and branches), and
/// the list of a `pop`/`ldm`.
fn written_registers(mnemonic: &str, operands: &str) -> Vec<String> {
    let base = mnemonic.trim_end_matches(".w").trim_end_matches(".n");
    const READ_ONLY: [&str; 10] = ["str", "stm", "push", "vst", "vpush", "cmp", "cmn", "tst", "teq", "cb"];
    if base.starts_with("pop") || base.starts_with("ldm") {
        let list = operands.split_once('{').map_or("", |(_, l)| l).trim_end_matches('}');
        return list.split(',').map(|r| r.trim().to_string()).collect();
    }
    if READ_ONLY.iter().any(|p| base.starts_with(p)) || is_direct_branch(mnemonic) {
        return Vec::new();
    }
    operands.split(", ").next().map(|r| vec![r.trim().trim_end_matches('!').to_string()]).unwrap_or_default()
}

/// The number of registers in a list `{r4, r5, lr}` or `{d8-d15}`.
fn register_count(list: &str) -> Option<u32> {
    let inner = list.trim().strip_prefix('{')?.strip_suffix('}')?;
    let mut n = 0;
    for item in inner.split(',') {
        let item = item.trim();
        if let Some((a, b)) = item.split_once('-') {
            let index = |r: &str| r.trim().get(1..)?.parse::<u32>().ok();
            n += index(b)?.checked_sub(index(a)?)? + 1;
        } else if !item.is_empty() {
            n += 1;
        }
    }
    Some(n)
}

/// An immediate `#0xd0` or `#208` (sign kept).
fn immediate(text: &str) -> Option<i64> {
    let t = text.trim().trim_end_matches('!').trim_end_matches(']').trim().strip_prefix('#')?;
    let (neg, t) = t.strip_prefix('-').map_or((false, t), |t| (true, t));
    let v = match t.strip_prefix("0x") {
        Some(h) => i64::from_str_radix(h, 16).ok()?,
        None => t.parse().ok()?,
    };
    Some(if neg { -v } else { v })
}

/// Bytes the instruction moves the stack pointer down by a constant; `Err`
/// when it moves it by a register.
fn stack_decrement(mnemonic: &str, operands: &str) -> Result<u32, ()> {
    let base = mnemonic.trim_end_matches(".w").trim_end_matches(".n");
    let ops: Vec<&str> = operands.splitn(2, ", ").collect();
    match base {
        "push" => Ok(4 * register_count(operands).ok_or(())?),
        "vpush" => {
            let per = if operands.contains('d') { 8 } else { 4 };
            Ok(per * register_count(operands).ok_or(())?)
        }
        "stmdb" | "stmfd" | "vstmdb" if operands.starts_with("sp!,") => {
            let list = &operands["sp!,".len()..];
            let per = if base == "vstmdb" && list.contains('d') { 8 } else { 4 };
            Ok(per * register_count(list).ok_or(())?)
        }
        "str" | "strd" | "strb" | "strh" | "vstr" if operands.ends_with("]!") && operands.contains("[sp, #-") => {
            let offset = operands.rsplit_once("#-").ok_or(())?.1;
            immediate(&format!("#{offset}")).map(|v| v as u32).ok_or(())
        }
        "sub" | "subw" | "subs" if ops.first() == Some(&"sp") => {
            let rest: Vec<&str> = operands.split(", ").map(str::trim).collect();
            // `sub sp, #n`, `sub sp, sp, #n`; `sub sp, rN` moves by a register;
            // `sub sp, r7, #n` restores the stack pointer from the frame pointer.
            match rest.as_slice() {
                ["sp", imm] | ["sp", "sp", imm] if imm.starts_with('#') => {
                    immediate(imm).map(|v| v.max(0) as u32).ok_or(())
                }
                ["sp", r] | ["sp", "sp", r] if !r.starts_with('#') => Err(()),
                _ => Ok(0),
            }
        }
        "add" | "adds" if ops.first() == Some(&"sp") => {
            let rest: Vec<&str> = operands.split(", ").map(str::trim).collect();
            match rest.as_slice() {
                ["sp", imm] | ["sp", "sp", imm] if imm.starts_with('#') => {
                    Ok(immediate(imm).map(|v| (-v).max(0) as u32).ok_or(())?)
                }
                ["sp", r] | ["sp", "sp", r] if !r.starts_with('#') => Err(()),
                _ => Ok(0),
            }
        }
        _ => Ok(0),
    }
}

/// `mov sp, rN`, or `sub`/`add sp, rN, #n` with rN not `sp`: the stack
/// pointer set from another register.
fn sets_sp_from_register(mnemonic: &str, operands: &str) -> bool {
    let base = mnemonic.trim_end_matches(".w").trim_end_matches(".n");
    let ops: Vec<&str> = operands.split(", ").map(str::trim).collect();
    match (base, ops.as_slice()) {
        ("mov", ["sp", r]) => *r != "sp",
        ("sub" | "subw" | "add" | "addw", ["sp", r, imm]) => *r != "sp" && imm.starts_with('#'),
        _ => false,
    }
}

/// True for the branch mnemonics whose operand is an address: `b`, `bl`,
/// `b<cond>`, with `.w`/`.n`, and `cbz`/`cbnz`.
fn is_direct_branch(mnemonic: &str) -> bool {
    const CONDITIONS: [&str; 15] =
        ["", "eq", "ne", "cs", "hs", "cc", "lo", "mi", "pl", "vs", "vc", "hi", "ls", "ge", "lt"];
    const MORE: [&str; 3] = ["gt", "le", "al"];
    let m = mnemonic.trim_end_matches(".w").trim_end_matches(".n");
    if m == "cbz" || m == "cbnz" || m == "bl" {
        return true;
    }
    m.strip_prefix('b').is_some_and(|c| CONDITIONS.contains(&c) || MORE.contains(&c))
}

/// The indirect control transfers: `blx rN`, `bx rN` (not `lr`), any write
/// of `pc` that is not a return from the stack.
fn is_indirect(mnemonic: &str, operands: &str) -> bool {
    let base = mnemonic.trim_end_matches(".w").trim_end_matches(".n");
    if base.starts_with("blx") {
        return true;
    }
    if base.starts_with("bx") {
        return operands != "lr";
    }
    match base {
        "pop" | "vpop" | "tbb" | "tbh" => false,
        "ldm" | "ldmia" | "ldmfd" => operands.contains("pc}") && !operands.starts_with("sp!"),
        "ldr" if operands.starts_with("pc, [sp], #") => false,
        _ => operands.split(", ").next() == Some("pc"),
    }
}

/// An offset table's state in a register: (table's address, entry bytes,
/// whether the entry is doubled yet).
type OffsetState = (u32, u32, bool);

/// One step of the offset-table pattern: the register, `pc + 4` if it now
/// holds that plus an index, and its new table state.
type OffsetStep = (String, Option<u32>, Option<OffsetState>);

/// The functions of an `llvm-objdump -d --no-show-raw-insn` listing.
pub fn parse_disassembly(text: &str) -> Result<Vec<Function>> {
    let mut functions: Vec<Function> = Vec::new();
    // Data words by address, and which register holds which literal's value
    // (Thumb-1 code moves the stack pointer by more than 508 bytes with
    // `ldr rN, [pc, #k]; add sp, rN`).
    let mut words: HashMap<u32, u32> = HashMap::new();
    let mut literal_in: HashMap<String, u32> = HashMap::new();
    // Thumb-1 switch tables: `adr rM, #k; ldr rN, [rM, rI]; mov pc, rN`.
    let mut address_in: HashMap<String, u32> = HashMap::new();
    let mut table_entry_in: HashMap<String, u32> = HashMap::new();
    // and offset tables: `add rX, pc; ldrb|ldrh rX, [rX, #4]; lsls rX, rX, #1; add pc, rX`.
    let mut bytes: HashMap<u32, u8> = HashMap::new();
    let mut pc_plus_in: HashMap<String, u32> = HashMap::new();
    let mut offset_in: HashMap<String, OffsetState> = HashMap::new();
    // Bytes some `ldr rN, [pc, #k]` reads: a literal pool, where a table ends.
    let mut literals: std::collections::HashSet<u32> = std::collections::HashSet::new();
    for line in text.lines() {
        if let Some(header) = line.strip_suffix(">:") {
            if let Some((addr, name)) = header.split_once(" <") {
                if let Ok(start) = u32::from_str_radix(addr.trim(), 16) {
                    functions.push(Function {
                        name: name.to_string(),
                        start,
                        end: start,
                        frame_from_code: 0,
                        dynamic_sp: None,
                        sp_from_register: None,
                        indirect: None,
                        undecoded: None,
                        sp_by_literal: Vec::new(),
                        jump_tables: Vec::new(),
                        offset_tables: Vec::new(),
                        targets: Vec::new(),
                    });
                    literal_in.clear();
                    address_in.clear();
                    table_entry_in.clear();
                    pc_plus_in.clear();
                    offset_in.clear();
                    continue;
                }
            }
        }
        let Some((addr, mnemonic, operands, comment)) = instruction(line) else { continue };
        let Some(f) = functions.last_mut() else { continue };
        // Data in the code (`.word`, `.short`) is no instruction; an
        // instruction the disassembler cannot decode (`<unknown>`: a CPU it
        // was not told about) leaves the function without a bound.
        if mnemonic.starts_with('.') {
            let raw = line.split_once(':').map_or("", |(_, r)| r).split('\t').next().unwrap_or("");
            for (k, b) in raw.split_whitespace().enumerate() {
                if let Ok(b) = u8::from_str_radix(b, 16) {
                    bytes.insert(addr + k as u32, b);
                }
            }
            if mnemonic == ".word" {
                if let Ok(v) = u32::from_str_radix(operands.trim_start_matches("0x"), 16) {
                    words.insert(addr, v);
                }
            }
            f.end = f.end.max(addr + 2);
            continue;
        }
        if mnemonic.starts_with('<') {
            f.undecoded.get_or_insert_with(|| format!("{addr:#x}: {mnemonic}"));
            f.end = f.end.max(addr + 2);
            continue;
        }
        f.end = f.end.max(addr + 2);
        let by_literal = match operands.strip_prefix("sp, ").map(|r| r.trim_start_matches("sp, ")) {
            Some(r) if mnemonic == "add" => literal_in.get(r).copied(),
            _ => None,
        };
        match (by_literal, stack_decrement(mnemonic, operands)) {
            (Some(literal), _) => f.sp_by_literal.push((literal, format!("{addr:#x}: {mnemonic} {operands}"))),
            (None, Ok(n)) => f.frame_from_code += n,
            (None, Err(())) => {
                f.dynamic_sp.get_or_insert_with(|| format!("{addr:#x}: {mnemonic} {operands}"));
            }
        }
        let table_jump = match operands.strip_prefix("pc, ") {
            Some(r) if mnemonic == "mov" => table_entry_in.get(r).copied(),
            _ => None,
        };
        let offset_jump = match operands.strip_prefix("pc, ") {
            Some(r) if mnemonic == "add" => offset_in.get(r).filter(|o| o.2).map(|&(t, w, _)| (t, w)),
            _ => None,
        };
        // The offset-table steps, each from the state the one before left.
        let offset_step: Option<OffsetStep> = {
            let ops: Vec<&str> = operands.split(", ").collect();
            match (mnemonic, ops.as_slice()) {
                ("add", [r, "pc"]) => Some((r.to_string(), Some(addr + 4), None)),
                ("ldrb" | "ldrh", [r, base, "#0x4]"]) if base.strip_prefix('[') == Some(*r) => {
                    let width = if mnemonic == "ldrb" { 1 } else { 2 };
                    pc_plus_in.get(*r).map(|&p| (r.to_string(), None, Some((p + 4, width, false))))
                }
                ("lsls", [r, r2, "#0x1"]) if r == r2 => {
                    offset_in.get(*r).filter(|o| !o.2).map(|&(t, w, _)| (r.to_string(), None, Some((t, w, true))))
                }
                _ => None,
            }
        };
        // ldr rN, [rM, rI] with rM an adr address: rN becomes a table entry.
        let table_entry = match operands.split_once(", [") {
            Some((r, mem)) if mnemonic == "ldr" => mem
                .trim_end_matches(']')
                .split_once(", ")
                .filter(|(_, index)| !index.starts_with('#'))
                .and_then(|(base, _)| address_in.get(base))
                .map(|&t| (r.to_string(), t)),
            _ => None,
        };
        if sets_sp_from_register(mnemonic, operands) {
            f.sp_from_register.get_or_insert_with(|| format!("{addr:#x}: {mnemonic} {operands}"));
        }
        for r in written_registers(mnemonic, operands) {
            literal_in.remove(&r);
            address_in.remove(&r);
            table_entry_in.remove(&r);
            pc_plus_in.remove(&r);
            offset_in.remove(&r);
        }
        if let Some((r, t)) = table_entry {
            table_entry_in.insert(r, t);
        }
        if let Some((r, pc, offset)) = offset_step {
            pc_plus_in.remove(&r);
            offset_in.remove(&r);
            if let Some(pc) = pc {
                pc_plus_in.insert(r.clone(), pc);
            }
            if let Some(o) = offset {
                offset_in.insert(r, o);
            }
        }
        if mnemonic == "adr" {
            if let Some((r, k)) = operands.split_once(", ") {
                if let Some(k) = k.split_whitespace().next().and_then(immediate) {
                    let pc = (addr + 4) & !3;
                    address_in.insert(r.to_string(), (i64::from(pc) + k) as u32);
                }
            }
        }
        if let Some(table) = table_jump {
            f.jump_tables.push((table, format!("{addr:#x}: {mnemonic} {operands}")));
        } else if let Some((table, width)) = offset_jump {
            f.offset_tables.push((table, width, addr + 4, format!("{addr:#x}: {mnemonic} {operands}")));
        } else if is_indirect(mnemonic, operands) {
            f.indirect.get_or_insert_with(|| format!("{addr:#x}: {mnemonic} {operands}"));
        }
        if mnemonic == "ldr" {
            if let (Some((r, rest)), Some(at)) = (operands.split_once(", "), comment.strip_prefix("0x")) {
                if rest.starts_with("[pc,") {
                    if let Some(Ok(a)) = at.split_whitespace().next().map(|a| u32::from_str_radix(a, 16)) {
                        literal_in.insert(r.to_string(), a);
                        literals.extend(a..a + 4);
                    }
                }
            }
        }
        if is_direct_branch(mnemonic) {
            let target = operands
                .rsplit(", ")
                .next()
                .and_then(|t| t.split_whitespace().next())
                .and_then(|t| u32::from_str_radix(t.trim_start_matches("0x"), 16).ok())
                .with_context(|| {
                    format!("{}: branch without an address at {addr:#x}: {mnemonic} {operands}", f.name)
                })?;
            f.targets.push(target);
        }
    }
    // The literals' values: negative ones move the stack pointer down.
    for f in &mut functions {
        for (literal, at) in std::mem::take(&mut f.sp_by_literal) {
            match words.get(&literal) {
                Some(&v) => f.frame_from_code += (v as i32).min(0).unsigned_abs(),
                None => {
                    f.dynamic_sp.get_or_insert(format!("{at} (no data word at {literal:#x})"));
                }
            }
        }
    }
    // A function ends where the next one starts, at most.
    functions.sort_by_key(|f| f.start);
    for i in 1..functions.len() {
        let next = functions[i].start;
        if functions[i - 1].end > next {
            functions[i - 1].end = next;
        }
    }
    // A switch table is the run of data words at its address; a jump through
    // it stays in the function when every entry does (else it is indirect).
    for f in &mut functions {
        for (table, at) in std::mem::take(&mut f.jump_tables) {
            let mut entries = 0;
            let mut a = table;
            while let Some(&v) = words.get(&a).filter(|_| a < f.end && !literals.contains(&a)) {
                let target = v & !1;
                if target < f.start || target >= f.end {
                    f.indirect.get_or_insert(format!("{at} (table entry {v:#x} outside the function)"));
                }
                entries += 1;
                a += 4;
            }
            if entries == 0 {
                f.indirect.get_or_insert(format!("{at} (no table at {table:#x})"));
            }
        }
        for (table, width, base, at) in std::mem::take(&mut f.offset_tables) {
            let mut entries = 0;
            let mut a = table;
            while let (Some(&lo), hi) = (bytes.get(&a).filter(|_| !literals.contains(&a)), bytes.get(&(a + 1))) {
                let entry = match (width, hi) {
                    (1, _) => u32::from(lo),
                    (_, Some(&hi)) => u32::from(lo) | u32::from(hi) << 8,
                    _ => break,
                };
                let target = base + 2 * entry;
                if target < f.start || target >= f.end {
                    f.indirect.get_or_insert(format!(
                        "{at} (table entry {entry:#x} leads to {target:#x}, outside the function)"
                    ));
                }
                entries += 1;
                a += width;
            }
            if entries == 0 {
                f.indirect.get_or_insert(format!("{at} (no table at {table:#x})"));
            }
        }
    }
    Ok(functions)
}

/// The `.stack_sizes` section: (address u32 little-endian, ULEB128 size) pairs.
pub fn parse_stack_sizes(bytes: &[u8]) -> Result<HashMap<u32, u32>> {
    let mut out = HashMap::new();
    let mut i = 0;
    while i < bytes.len() {
        let addr = bytes.get(i..i + 4).ok_or_else(|| anyhow!(".stack_sizes ends inside an address at byte {i}"))?;
        let addr = u32::from_le_bytes([addr[0], addr[1], addr[2], addr[3]]) & !1;
        i += 4;
        let (mut size, mut shift) = (0u64, 0u32);
        loop {
            let b = *bytes.get(i).ok_or_else(|| anyhow!(".stack_sizes ends inside a size at byte {i}"))?;
            i += 1;
            size |= u64::from(b & 0x7f) << shift;
            shift += 7;
            if b & 0x80 == 0 {
                break;
            }
            if shift > 35 {
                bail!(".stack_sizes: a size longer than 5 bytes at byte {i}");
            }
        }
        let size = u32::try_from(size).map_err(|_| anyhow!(".stack_sizes: size {size} too large"))?;
        // Functions folded by the linker share an address: the larger counts.
        let e = out.entry(addr).or_insert(size);
        *e = (*e).max(size);
    }
    Ok(out)
}

impl Program {
    /// The program from its functions and the compiler's frames (by address).
    pub fn new(functions: Vec<Function>, compiler: HashMap<u32, u32>) -> Self {
        Self { functions, compiler, strict: false }
    }

    fn index_of_address(&self, addr: u32) -> Option<usize> {
        let i = self.functions.partition_point(|f| f.start <= addr).checked_sub(1)?;
        (addr < self.functions[i].end).then_some(i)
    }

    /// The start address of the function named `name`, the demangler's hash
    /// suffix (`::h0123456789abcdef`) optional; an error if none or several match.
    pub fn find(&self, name: &str) -> Result<u32> {
        let matching: Vec<&Function> =
            self.functions.iter().filter(|f| f.name == name || without_hash(&f.name) == name).collect();
        match matching.as_slice() {
            [] => bail!("root {name}: no such function in the disassembly"),
            [f] => Ok(f.start),
            [f, rest @ ..] if rest.iter().all(|g| g.start == f.start) => Ok(f.start),
            many => bail!("root {name}: {} functions match; name one by its hash", many.len()),
        }
    }

    /// Every unmangled (C) symbol that starts with `prefix`, by name; Rust
    /// paths (`ualfd_capi::…`) are not entry points.
    pub fn names_with_prefix(&self, prefix: &str) -> Vec<String> {
        let mut v: Vec<String> = self
            .functions
            .iter()
            .filter(|f| f.name.starts_with(prefix) && !f.name.contains("::") && !f.name.contains('<'))
            .map(|f| f.name.clone())
            .collect();
        v.sort();
        v.dedup();
        v
    }

    fn frame(&self, i: usize) -> Result<u32> {
        let f = &self.functions[i];
        match (self.compiler.get(&f.start), &f.dynamic_sp) {
            (Some(&c), _) => Ok(c.max(f.frame_from_code)),
            (None, None) => match &f.sp_from_register {
                Some(at) if self.strict => bail!(
                    "{}: sets the stack pointer from a register ({at}) and has no compiler frame: no bound",
                    f.name
                ),
                _ => Ok(f.frame_from_code),
            },
            (None, Some(at)) => bail!(
                "{}: moves the stack pointer by a register ({at}) and the ELF has no compiler frame for it: no bound",
                f.name
            ),
        }
    }

    /// The bound of the function named `root`, and which frames it used.
    pub fn bound(&self, root: &str, sources: &mut FrameSources) -> Result<Bound> {
        let start = self.find(root)?;
        let i = self.index_of_address(start).ok_or_else(|| anyhow!("root {root}: no code"))?;
        let mut memo: HashMap<usize, Bound> = HashMap::new();
        let mut on_path: Vec<usize> = Vec::new();
        let mut reached: BTreeSet<usize> = BTreeSet::new();
        let b = self.walk(i, &mut memo, &mut on_path, &mut reached)?;
        for &j in &reached {
            if !sources.seen.insert(j) {
                continue;
            }
            let f = &self.functions[j];
            sources.reached += 1;
            if !self.compiler.contains_key(&f.start) {
                sources.without_compiler.push(short(&f.name));
            }
            if let Some(&c) = self.compiler.get(&f.start) {
                sources.from_compiler += 1;
                if f.frame_from_code > c {
                    sources
                        .code_above_compiler
                        .push(format!("{} (code {} B, compiler {c} B)", f.name, f.frame_from_code));
                } else if c > f.frame_from_code {
                    sources.compiler_above_code += 1;
                }
            }
        }
        Ok(b)
    }

    fn walk(
        &self,
        i: usize,
        memo: &mut HashMap<usize, Bound>,
        on_path: &mut Vec<usize>,
        reached: &mut BTreeSet<usize>,
    ) -> Result<Bound> {
        if let Some(b) = memo.get(&i) {
            return Ok(b.clone());
        }
        let f = &self.functions[i];
        if on_path.contains(&i) {
            let cycle: Vec<&str> =
                on_path.iter().skip_while(|&&j| j != i).map(|&j| self.functions[j].name.as_str()).collect();
            bail!("recursion: {} -> {}: no bound", cycle.join(" -> "), f.name);
        }
        if let Some(at) = &f.indirect {
            bail!("{}: an indirect call or jump ({at}): no bound", f.name);
        }
        if let Some(at) = &f.undecoded {
            bail!("{}: an instruction the disassembler could not decode ({at}; is --mcpu right?): no bound", f.name);
        }
        reached.insert(i);
        let frame = self.frame(i)?;
        on_path.push(i);
        let mut deepest = Bound { bytes: 0, path: Vec::new() };
        for &t in &f.targets {
            let j = self
                .index_of_address(t)
                .ok_or_else(|| anyhow!("{}: branches to {t:#x}, which is in no function: no bound", f.name))?;
            if j == i {
                continue;
            }
            let b = self.walk(j, memo, on_path, reached)?;
            if b.bytes > deepest.bytes || deepest.path.is_empty() {
                deepest = b;
            }
        }
        on_path.pop();
        let mut path = vec![(f.name.clone(), frame)];
        path.extend(deepest.path);
        let b = Bound { bytes: frame + deepest.bytes, path };
        memo.insert(i, b.clone());
        Ok(b)
    }
}

/// The rustup `llvm-tools` binary `name` (scripts/setup.sh installs the component).
fn llvm_tool(name: &str) -> Result<PathBuf> {
    let out = Command::new("rustc").args(["--print", "sysroot"]).output().context("running rustc --print sysroot")?;
    let sysroot = PathBuf::from(String::from_utf8_lossy(&out.stdout).trim());
    let lib = sysroot.join("lib/rustlib");
    for entry in std::fs::read_dir(&lib).with_context(|| format!("reading {}", lib.display()))? {
        let p = entry?.path().join("bin").join(name);
        if p.is_file() {
            return Ok(p);
        }
    }
    bail!("{name} not found under {}: rustup component add llvm-tools", lib.display())
}

/// Reads `elf`'s disassembly and compiler frames.
pub fn load(elf: &Path, mcpu: &str) -> Result<Program> {
    if !elf.is_file() {
        bail!("{}: no such file", elf.display());
    }
    let out = Command::new(llvm_tool("llvm-objdump")?)
        .args(["-d", "--no-show-raw-insn", "--demangle", &format!("--mcpu={mcpu}")])
        .arg(elf)
        .output()
        .context("running llvm-objdump")?;
    if !out.status.success() {
        bail!("llvm-objdump {}: {}", elf.display(), String::from_utf8_lossy(&out.stderr).trim());
    }
    let functions =
        parse_disassembly(&String::from_utf8_lossy(&out.stdout)).with_context(|| elf.display().to_string())?;
    if functions.is_empty() {
        bail!("{}: no functions in its disassembly", elf.display());
    }
    let dump = std::env::temp_dir().join(format!("stack-sizes-{}.bin", std::process::id()));
    let status = Command::new(llvm_tool("llvm-objcopy")?)
        .arg(format!("--dump-section=.stack_sizes={}", dump.display()))
        .arg(elf)
        .arg(std::env::temp_dir().join(format!("stack-sizes-{}.elf", std::process::id())))
        .output()
        .context("running llvm-objcopy")?;
    let compiler = if status.status.success() {
        let bytes = std::fs::read(&dump).with_context(|| dump.display().to_string())?;
        let _ = std::fs::remove_file(&dump);
        parse_stack_sizes(&bytes).with_context(|| elf.display().to_string())?
    } else {
        HashMap::new()
    };
    let _ = std::fs::remove_file(std::env::temp_dir().join(format!("stack-sizes-{}.elf", std::process::id())));
    Ok(Program::new(functions, compiler))
}

/// `xtask stack-bound`'s arguments.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// The linked ELF.
    pub elf: PathBuf,
    /// The CPU the disassembler decodes for: cortex-m4 (with its FPU), cortex-m0.
    #[arg(long)]
    pub mcpu: String,
    /// A function to bound (repeatable).
    #[arg(long)]
    pub root: Vec<String>,
    /// Bound every unmangled function whose symbol starts with this, e.g. ualfd_.
    #[arg(long)]
    pub prefix: Option<String>,
    /// A painted measurement NAME=BYTES the bound must cover (repeatable; NAME becomes a
    /// root; the deepest of several for one NAME counts).
    #[arg(long)]
    pub painted: Vec<Painted>,
    /// Fail if any bound exceeds this many bytes.
    #[arg(long)]
    pub budget: u32,
    /// The table's label, e.g. the target.
    #[arg(long, default_value = "")]
    pub label: String,
    /// Fail unless the ELF has compiler frame records and every one equals the code's.
    #[arg(long)]
    pub require_compiler: bool,
}

/// A painted measurement to compare with: `NAME=BYTES`.
#[derive(Debug, Clone)]
pub struct Painted {
    pub root: String,
    pub bytes: u32,
}

impl std::str::FromStr for Painted {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        let (root, bytes) = s.rsplit_once('=').ok_or_else(|| format!("{s}: expected NAME=BYTES"))?;
        let bytes = bytes.parse().map_err(|_| format!("{s}: {bytes} is not a byte count"))?;
        Ok(Self { root: root.to_string(), bytes })
    }
}

/// `xtask stack-bound`: the bound of every root, a markdown table on stdout;
/// fails if a bound exceeds `budget`, is below a painted measurement, or
/// cannot be derived.
pub fn run(args: &Args) -> Result<()> {
    let Args { elf, mcpu, root: roots, prefix, painted, budget, label, require_compiler } = args;
    let (budget, elf) = (*budget, elf.as_path());
    let mut program = load(elf, mcpu)?;
    program.strict = *require_compiler;
    let mut names: Vec<String> = roots.to_vec();
    if let Some(p) = prefix.as_deref() {
        let found = program.names_with_prefix(p);
        if found.is_empty() {
            bail!("{}: no function starts with {p}", elf.display());
        }
        names.extend(found);
    }
    names.extend(painted.iter().map(|p| p.root.clone()));
    names.sort();
    names.dedup();
    if names.is_empty() {
        bail!("no roots: give --root, --prefix or --painted");
    }
    let mut sources = FrameSources::default();
    let mut failures = Vec::new();
    println!("| {label}: entry | bound (B) | painted (B) | deepest path (frames in B) |");
    println!("|---|---:|---:|---|");
    for name in &names {
        let b = program.bound(name, &mut sources)?;
        // A function painted in several situations: the deepest counts.
        let paint = painted.iter().filter(|p| &p.root == name).map(|p| p.bytes).max();
        let path: Vec<String> = b.path.iter().take(4).map(|(n, f)| format!("{} {f}", short(n))).collect();
        let more = if b.path.len() > 4 { format!(" … ({} deep)", b.path.len()) } else { String::new() };
        println!(
            "| `{name}` | {} | {} | {}{more} |",
            b.bytes,
            paint.map_or("–".to_string(), |p| p.to_string()),
            path.join(" → ")
        );
        if b.bytes > budget {
            failures.push(format!("{name}: bound {} B exceeds the budget of {budget} B", b.bytes));
        }
        if let Some(p) = paint {
            if p > b.bytes {
                failures.push(format!(
                    "{name}: painted {p} B exceeds the bound {} B: the analysis misses something",
                    b.bytes
                ));
            }
        }
    }
    println!();
    println!(
        "{label}: {} roots, budget {budget} B; frames of {} reached functions, {} from the compiler's .stack_sizes (the rest from the code alone); code above the compiler's figure in {} ({}), the compiler's above the code's in {}; every bound counts the larger.",
        names.len(),
        sources.reached,
        sources.from_compiler,
        sources.code_above_compiler.len(),
        if sources.code_above_compiler.is_empty() { "none".to_string() } else { sources.code_above_compiler.join("; ") },
        sources.compiler_above_code
    );
    if sources.from_compiler > 0 {
        sources.without_compiler.sort();
        println!();
        println!("{label}: without a compiler record: {}.", sources.without_compiler.join(", "));
    }
    if *require_compiler {
        if sources.from_compiler == 0 {
            failures.push("no compiler frame records (.stack_sizes) in the ELF".to_string());
        }
        if sources.compiler_above_code > 0 || !sources.code_above_compiler.is_empty() {
            failures.push(format!(
                "the code's frames and the compiler's disagree in {} functions: the code reader is not to be trusted alone",
                sources.compiler_above_code + sources.code_above_compiler.len()
            ));
        }
    }
    if !failures.is_empty() {
        bail!("{}: {}", elf.display(), failures.join("; "));
    }
    Ok(())
}

/// `name` without the demangler's trailing hash `::h` + 16 hex digits.
fn without_hash(name: &str) -> &str {
    match name.rsplit_once("::h") {
        Some((head, hash)) if hash.len() == 16 && hash.chars().all(|c| c.is_ascii_hexdigit()) => head,
        _ => name,
    }
}

/// A readable short form of a demangled symbol: legacy escapes decoded,
/// generic arguments and the hash left out (`mdn_core::network::Network<…>::load`).
fn short(name: &str) -> String {
    let decoded = without_hash(name)
        .replace("$LT$", "<")
        .replace("$GT$", ">")
        .replace("$C$", ",")
        .replace("$u20$", " ")
        .replace("..", "::");
    // A legacy-mangled impl path starts `_<`.
    let decoded = decoded.strip_prefix('_').filter(|d| d.starts_with('<')).unwrap_or(&decoded);
    let mut out = String::new();
    let mut depth = 0usize;
    for c in decoded.chars() {
        match c {
            '<' => {
                if depth == 0 {
                    out.push_str("<…>");
                }
                depth += 1;
            }
            '>' if depth > 0 => depth -= 1,
            _ if depth == 0 => out.push(c),
            _ => {}
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    const LISTING: &str = "
00000000 <root>:
       0:      \tpush\t{r4, r5, r7, lr}
       2:      \tsub\tsp, #0x10
       4:      \tbl\t0x20 <leaf>           @ imm = #0x1a
       8:      \tcbz\tr0, 0x10 <root+0x10>
       a:      \tb.w\t0x30 <deep>
       e:      \tpop\t{r4, r5, r7, pc}
      10:      \tadd\tsp, #0x10
      12:      \tpop\t{r4, r5, r7, pc}

00000020 <leaf>:
      20:      \tpush\t{r7, lr}
      22:      \tpop\t{r7, pc}
      24:      \t.word\t0x12345678

00000030 <deep>:
      30:      \tpush.w\t{r4, r5, r6, r7, r8, lr}
      34:      \tvpush\t{d8, d9, d10, d11}
      38:      \tsub.w\tsp, sp, #0x100
      3c:      \tbl\t0x20 <leaf>
      40:      \tsub.w\tsp, r7, #0x18
      44:      \tvpop\t{d8, d9, d10, d11}
      48:      \tpop.w\t{r4, r5, r6, r7, r8, pc}
";

    fn program(listing: &str) -> Program {
        Program::new(parse_disassembly(listing).unwrap(), HashMap::new())
    }

    #[test]
    fn frames_from_the_code_and_the_deepest_path() {
        let p = program(LISTING);
        let mut s = FrameSources::default();
        let b = p.bound("root", &mut s).unwrap();
        // root 16 + 16; deep 24 + 32 + 256; leaf 8.
        assert_eq!(b.path, vec![("root".into(), 32), ("deep".into(), 312), ("leaf".into(), 8)]);
        assert_eq!(b.bytes, 352);
        assert_eq!(s.reached, 3);
        assert_eq!(p.bound("leaf", &mut s).unwrap().bytes, 8);
    }

    #[test]
    fn the_compiler_frame_counts_when_larger_and_a_smaller_one_is_reported() {
        let f = parse_disassembly(LISTING).unwrap();
        let p = Program::new(f, HashMap::from([(0x20, 64), (0x30, 100)]));
        let mut s = FrameSources::default();
        let b = p.bound("root", &mut s).unwrap();
        assert_eq!(b.bytes, 32 + 312 + 64);
        assert_eq!(s.from_compiler, 2);
        assert_eq!(s.compiler_above_code, 1);
        assert_eq!(s.code_above_compiler.len(), 1);
        assert!(s.code_above_compiler[0].starts_with("deep"));
    }

    #[test]
    fn indirect_calls_recursion_and_stray_branches_have_no_bound() {
        let indirect = LISTING.replace("bl\t0x20 <leaf>           @ imm = #0x1a", "blx\tr3");
        let e = program(&indirect).bound("root", &mut FrameSources::default()).unwrap_err().to_string();
        assert!(e.contains("root: an indirect call") && e.contains("blx r3"), "{e}");
        let recursive = LISTING.replace("bl\t0x20 <leaf>\n", "bl\t0x0 <root>\n");
        let e = program(&recursive).bound("root", &mut FrameSources::default()).unwrap_err().to_string();
        assert!(e.contains("recursion: root -> deep -> root"), "{e}");
        let stray = LISTING.replace("b.w\t0x30 <deep>", "b.w\t0x90 <nowhere>");
        let e = program(&stray).bound("root", &mut FrameSources::default()).unwrap_err().to_string();
        assert!(e.contains("branches to 0x90"), "{e}");
        let undecoded = LISTING.replace("vpush\t{d8, d9, d10, d11}", "<unknown>");
        let e = program(&undecoded).bound("root", &mut FrameSources::default()).unwrap_err().to_string();
        assert!(e.contains("deep: an instruction the disassembler could not decode"), "{e}");
        let dynamic = LISTING.replace("sub.w\tsp, sp, #0x100", "sub.w\tsp, sp, r2");
        let e = program(&dynamic).bound("root", &mut FrameSources::default()).unwrap_err().to_string();
        assert!(e.contains("deep: moves the stack pointer by a register"), "{e}");
        // A frame-pointer restore is accepted from the code alone, but not
        // where every compiled function should have a compiler figure.
        let mut strict = program(LISTING);
        assert_eq!(strict.bound("deep", &mut FrameSources::default()).unwrap().bytes, 320);
        strict.strict = true;
        let e = strict.bound("deep", &mut FrameSources::default()).unwrap_err().to_string();
        assert!(e.contains("deep: sets the stack pointer from a register (0x40: sub.w sp, r7, #0x18)"), "{e}");
        // With a compiler figure the register move is bounded.
        let p = Program::new(parse_disassembly(&dynamic).unwrap(), HashMap::from([(0x30, 400)]));
        assert_eq!(p.bound("deep", &mut FrameSources::default()).unwrap().bytes, 408);
        let e = program(LISTING).bound("absent", &mut FrameSources::default()).unwrap_err().to_string();
        assert!(e.contains("root absent: no such function"), "{e}");
        // A root by its name without the hash; ambiguous when two share it.
        let hashed = LISTING.replace("<leaf>:", "<m::leaf::h0123456789abcdef>:");
        assert_eq!(program(&hashed).bound("m::leaf", &mut FrameSources::default()).unwrap().bytes, 8);
        let twice = format!("{hashed}\n00000050 <m::leaf::h0123456789abcdee>:\n      50:      \tbx\tlr\n");
        let e = program(&twice).bound("m::leaf", &mut FrameSources::default()).unwrap_err().to_string();
        assert!(e.contains("2 functions match"), "{e}");
    }

    #[test]
    fn thumb1_frames_moved_by_a_literal() {
        let listing = "
00000100 <big>:
     100:      \tpush\t{r4, r5, r6, r7, lr}
     102:      \tldr\tr6, [pc, #0x8]         @ 0x10c <big+0xc>
     104:      \tadd\tsp, r6
     106:      \tsubs\tr6, r7, #0x7
     108:      \tmov\tsp, r6
     10a:      \tpop\t{r4, r5, r6, r7, pc}
     10c: 00 e0 ff ff  \t.word\t0xffffe000
";
        let p = program(listing);
        assert_eq!(p.bound("big", &mut FrameSources::default()).unwrap().bytes, 20 + 0x2000);
        // The register overwritten between the load and the move: no bound.
        let clobbered = listing.replace("     104:", "     103:      \tmovs\tr6, #0x1\n     104:");
        let e = program(&clobbered).bound("big", &mut FrameSources::default()).unwrap_err().to_string();
        assert!(e.contains("moves the stack pointer by a register"), "{e}");
        // A literal that is no data word: no bound.
        let missing = listing.replace("     10c: 00 e0 ff ff  \t.word\t0xffffe000\n", "");
        let e = program(&missing).bound("big", &mut FrameSources::default()).unwrap_err().to_string();
        assert!(e.contains("no data word at 0x10c"), "{e}");
    }

    #[test]
    fn thumb1_switch_tables_stay_in_the_function() {
        let listing = "
00000200 <switch>:
     200:      \tlsls\tr0, r4, #0x2
     202:      \tadr\tr2, #4 <switch+0x8>
     204:      \tldr\tr2, [r2, r0]
     206:      \tmov\tpc, r2
     208: 11 02 00 00  \t.word\t0x00000211
     20c: 15 02 00 00  \t.word\t0x00000215
     210:      \tbx\tlr
     212:      \tmov\tr8, r8
     214:      \tbx\tlr
";
        assert_eq!(program(listing).bound("switch", &mut FrameSources::default()).unwrap().bytes, 0);
        let outside = listing.replace("0x00000215", "0x00000301");
        let e = program(&outside).bound("switch", &mut FrameSources::default()).unwrap_err().to_string();
        assert!(e.contains("table entry 0x301 outside the function"), "{e}");
        let untracked = listing.replace("ldr\tr2, [r2, r0]", "ldr\tr2, [r3, r0]");
        let e = program(&untracked).bound("switch", &mut FrameSources::default()).unwrap_err().to_string();
        assert!(e.contains("an indirect call or jump (0x206: mov pc, r2)"), "{e}");
    }

    #[test]
    fn thumb1_offset_tables_stay_in_the_function() {
        // The table after `add pc` at 0x306: entries 1 and 2 -> 0x30a + 2, + 4.
        let listing = "
00000300 <offsets>:
     300:      \tadd\tr2, pc
     302:      \tldrb\tr2, [r2, #0x4]
     304:      \tlsls\tr2, r2, #0x1
     306:      \tadd\tpc, r2
     308: 01 02\t.short\t0x0201
     30a:      \tbx\tlr
     30c:      \tbx\tlr
     30e:      \tbx\tlr
";
        // A literal after the table ends it: its bytes are no entries.
        let with_pool = listing
            .replace("     308: 01 02\t.short\t0x0201\n", "     308: 01 02 e4 f6  \t.word\t0xf6e40201\n")
            .replace(
                "     30a:      \tbx\tlr\n",
                "     30c:      \tldr\tr1, [pc, #0x0]         @ 0x30a <offsets+0xa>\n",
            );
        assert_eq!(program(&with_pool).bound("offsets", &mut FrameSources::default()).unwrap().bytes, 0);
        assert_eq!(program(listing).bound("offsets", &mut FrameSources::default()).unwrap().bytes, 0);
        let outside = listing.replace("01 02\t.short\t0x0201", "01 40\t.short\t0x4001");
        let e = program(&outside).bound("offsets", &mut FrameSources::default()).unwrap_err().to_string();
        assert!(e.contains("table entry 0x40 leads to 0x38a, outside the function"), "{e}");
        let clobbered = listing.replace("     302:", "     301:      \tmovs\tr2, #0x0\n     302:");
        let e = program(&clobbered).bound("offsets", &mut FrameSources::default()).unwrap_err().to_string();
        assert!(e.contains("an indirect call or jump (0x306: add pc, r2)"), "{e}");
        let unscaled = listing.replace("     304:      \tlsls\tr2, r2, #0x1\n", "");
        let e = program(&unscaled).bound("offsets", &mut FrameSources::default()).unwrap_err().to_string();
        assert!(e.contains("an indirect call or jump (0x306: add pc, r2)"), "{e}");
    }

    #[test]
    fn returns_and_table_branches_are_not_indirect() {
        for (m, o) in
            [("bx", "lr"), ("pop", "{r4, pc}"), ("ldr", "pc, [sp], #4"), ("tbb", "[pc, r0]"), ("ldm", "sp!, {r4, pc}")]
        {
            assert!(!is_indirect(m, o), "{m} {o}");
        }
        for (m, o) in [
            ("blx", "r2"),
            ("blxne", "r2"),
            ("bx", "r0"),
            ("mov", "pc, r1"),
            ("ldr.w", "pc, [r0, #4]"),
            ("ldm", "r0, {r4, pc}"),
        ] {
            assert!(is_indirect(m, o), "{m} {o}");
        }
        assert!(is_direct_branch("bls") && is_direct_branch("bne.w") && is_direct_branch("cbnz"));
        assert!(!is_direct_branch("bic") && !is_direct_branch("bfi") && !is_direct_branch("bkpt"));
    }

    #[test]
    fn stack_moves_by_form() {
        assert_eq!(stack_decrement("str", "r8, [sp, #-4]!"), Ok(4));
        assert_eq!(stack_decrement("stmdb", "sp!, {r8, r9, r10, r11}"), Ok(16));
        assert_eq!(stack_decrement("vpush", "{d8-d15}"), Ok(64));
        assert_eq!(stack_decrement("vpush", "{s16, s17}"), Ok(8));
        assert_eq!(stack_decrement("sub", "sp, #208"), Ok(208));
        assert_eq!(stack_decrement("subw", "sp, sp, #0x404"), Ok(0x404));
        assert_eq!(stack_decrement("add", "sp, #-0x10"), Ok(16));
        assert_eq!(stack_decrement("add", "sp, #0x10"), Ok(0));
        assert_eq!(stack_decrement("sub", "sp, r7, #0xc"), Ok(0));
        assert_eq!(stack_decrement("add", "sp, r3"), Err(()));
        assert_eq!(stack_decrement("sub", "sp, r3"), Err(()));
    }

    #[test]
    fn short_names_leave_out_generics_and_the_hash() {
        assert_eq!(
            short("mdn_core::network::Network<7, 100, <T as X>::Y>::load::h0123456789abcdef"),
            "mdn_core::network::Network<…>::load"
        );
        assert_eq!(short("ualfd_evaluate"), "ualfd_evaluate");
        assert_eq!(
            short("_$LT$mdn_core..network..Network$LT$_$C$_$GT$$u20$as$u20$X$GT$::infer::h98cc19ede83e030f"),
            "<…>::infer"
        );
    }

    #[test]
    fn stack_sizes_section() {
        // 0x9139 (Thumb bit) -> 312 (ULEB128 0xb8 0x02), 0x20 -> 8.
        let m = parse_stack_sizes(&[0x39, 0x91, 0, 0, 0xb8, 0x02, 0x20, 0, 0, 0, 8]).unwrap();
        assert_eq!(m, HashMap::from([(0x9138, 312), (0x20, 8)]));
        assert!(parse_stack_sizes(&[1, 2, 3]).is_err());
        assert!(parse_stack_sizes(&[0, 0, 0, 0, 0x80]).is_err());
    }
}
