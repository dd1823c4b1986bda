//! A reader of SPIR-V instructions, for the tests that check the Rust side
//! of the GPU interface (struct layouts, bindings, specialization
//! constants, the workgroup size) against the shaders' debug SPIR-V, which
//! keeps every name.

/// The instructions of a module: each opcode with its operand words.
pub fn instructions(spirv: &[u8]) -> Vec<(u32, Vec<u32>)> {
    let words: Vec<u32> = spirv
        .chunks_exact(4)
        .map(|c| u32::from_le_bytes(c.try_into().expect("four bytes")))
        .collect();
    assert_eq!(words[0], 0x0723_0203, "SPIR-V magic");
    let mut out = Vec::new();
    let mut at = 5;
    while at < words.len() {
        let (count, op) = ((words[at] >> 16) as usize, words[at] & 0xffff);
        out.push((op, words[at + 1..at + count.max(1)].to_vec()));
        at += count.max(1);
    }
    out
}

/// A literal string operand.
pub fn string(words: &[u32]) -> String {
    let bytes: Vec<u8> = words.iter().flat_map(|w| w.to_le_bytes()).collect();
    let end = bytes.iter().position(|&b| b == 0).unwrap_or(bytes.len());
    String::from_utf8_lossy(&bytes[..end]).into_owned()
}

pub const OP_NAME: u32 = 5;
pub const OP_CONSTANT: u32 = 43;
pub const OP_CONSTANT_COMPOSITE: u32 = 44;
pub const OP_SPEC_CONSTANT_COMPOSITE: u32 = 51;
pub const OP_MEMBER_NAME: u32 = 6;
pub const OP_TYPE_IMAGE: u32 = 25;
pub const OP_TYPE_SAMPLED_IMAGE: u32 = 27;
pub const OP_TYPE_RUNTIME_ARRAY: u32 = 29;
pub const OP_TYPE_STRUCT: u32 = 30;
pub const OP_TYPE_POINTER: u32 = 32;
pub const OP_VARIABLE: u32 = 59;
pub const OP_DECORATE: u32 = 71;
pub const OP_MEMBER_DECORATE: u32 = 72;
pub const DECORATION_SPEC_ID: u32 = 1;
pub const DECORATION_ARRAY_STRIDE: u32 = 6;
pub const DECORATION_BUILT_IN: u32 = 11;
pub const BUILT_IN_WORKGROUP_SIZE: u32 = 25;
pub const DECORATION_BINDING: u32 = 33;
pub const DECORATION_OFFSET: u32 = 35;
