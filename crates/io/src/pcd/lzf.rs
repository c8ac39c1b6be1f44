//! LZF, as PCL's `binary_compressed` PCD data uses it.
//!
//! Written here rather than taken from a crate: the decompressor is forty lines, and
//! every one of them must be checked against garbage input (a back-reference before the
//! start, a run past the end, output larger than declared), which a crate would have to be
//! audited for; the compressor is the plain single-hash-table LZF.

/// Decompresses `input`, which must expand to exactly `expected` bytes. Returns `None` on
/// any malformed input; never panics and never writes past `expected` bytes.
pub(crate) fn decompress(input: &[u8], expected: usize) -> Option<Vec<u8>> {
    // LZF expands at most ~88x (a 3-byte back-reference yields 264 bytes), so a claimed
    // size past that is a lie and is not allocated.
    if expected > input.len().saturating_mul(88).saturating_add(32) {
        return None;
    }
    let mut out = Vec::with_capacity(expected);
    let mut i = 0;
    while i < input.len() {
        let ctrl = input[i] as usize;
        i += 1;
        if ctrl < 32 {
            // A literal run of ctrl + 1 bytes.
            let run = input.get(i..i + ctrl + 1)?;
            if out.len() + run.len() > expected {
                return None;
            }
            out.extend_from_slice(run);
            i += ctrl + 1;
        } else {
            // A back-reference: length (ctrl >> 5) + 2, extended by a byte when 7 + 2.
            let mut len = ctrl >> 5;
            if len == 7 {
                len += *input.get(i)? as usize;
                i += 1;
            }
            len += 2;
            let low = *input.get(i)? as usize;
            i += 1;
            let distance = ((ctrl & 0x1f) << 8) + low + 1;
            if distance > out.len() || out.len() + len > expected {
                return None;
            }
            let start = out.len() - distance;
            // The source may overlap what is being written: copy byte by byte.
            for k in 0..len {
                let b = out[start + k];
                out.push(b);
            }
        }
    }
    (out.len() == expected).then_some(out)
}

const HASH_BITS: u32 = 14;
const MAX_OFFSET: usize = 1 << 13;
const MAX_REF: usize = (1 << 8) + (1 << 3);
const MAX_LITERAL: usize = 1 << 5;

/// Compresses `input` with LZF.
pub(crate) fn compress(input: &[u8]) -> Vec<u8> {
    let mut out = Vec::with_capacity(input.len() + input.len() / 16 + 16);
    let mut table = vec![usize::MAX; 1 << HASH_BITS];
    let hash = |i: usize| {
        let v = u32::from(input[i]) << 16 | u32::from(input[i + 1]) << 8 | u32::from(input[i + 2]);
        (v.wrapping_mul(2_654_435_761) >> (32 - HASH_BITS)) as usize
    };
    let mut literal_start = 0;
    let flush = |out: &mut Vec<u8>, from: usize, to: usize| {
        for chunk in input[from..to].chunks(MAX_LITERAL) {
            out.push((chunk.len() - 1) as u8);
            out.extend_from_slice(chunk);
        }
    };
    let mut i = 0;
    while i + 2 < input.len() {
        let h = hash(i);
        let candidate = table[h];
        table[h] = i;
        if candidate != usize::MAX
            && i - candidate <= MAX_OFFSET
            && input[candidate..candidate + 3] == input[i..i + 3]
        {
            let max = MAX_REF.min(input.len() - i);
            let mut len = 3;
            while len < max && input[candidate + len] == input[i + len] {
                len += 1;
            }
            flush(&mut out, literal_start, i);
            let distance = i - candidate - 1;
            let code = len - 2;
            if code < 7 {
                out.push(((code << 5) | (distance >> 8)) as u8);
            } else {
                out.push(((7 << 5) | (distance >> 8)) as u8);
                out.push((code - 7) as u8);
            }
            out.push((distance & 0xff) as u8);
            i += len;
            literal_start = i;
        } else {
            i += 1;
        }
    }
    flush(&mut out, literal_start, input.len());
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn known_stream_and_garbage() {
        // "aaaaaaaaaa": one literal then a back-reference of distance 1, length 9.
        let packed = [0u8, b'a', (7 << 5) as u8, 0, 0];
        assert_eq!(decompress(&packed, 10).unwrap(), b"aaaaaaaaaa");
        assert_eq!(decompress(&packed, 9), None);
        assert_eq!(decompress(&[0x20, 5], 4), None); // reference before the start
        assert_eq!(decompress(&[5, 1], 6), None); // literal past the end
        assert_eq!(decompress(&[0, 1], usize::MAX), None); // absurd claimed size
    }

    proptest! {
        #[test]
        fn round_trip(data in prop::collection::vec(prop_oneof![Just(0u8), Just(7u8), any::<u8>()], 0..3000)) {
            let packed = compress(&data);
            prop_assert_eq!(decompress(&packed, data.len()), Some(data));
        }

        #[test]
        fn garbage_never_panics(data in prop::collection::vec(any::<u8>(), 0..300), n in 0usize..5000) {
            let _ = decompress(&data, n);
        }
    }
}
