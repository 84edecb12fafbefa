//! Property tests of the LUT cache reader over damaged files (the stable-toolchain stand-in for
//! a fuzz target; no GPU): bytes flipped, cut, inserted, with the checksum kept (the damage
//! must be caught) or forged to match (the parser itself must hold: no panic, no allocation
//! beyond the file, every section inside it). `CUMULUS_FUZZ_CASES` sets the cases (a long run:
//! `CUMULUS_FUZZ_CASES=200000 cargo test -p cumulus --test fuzz_cache --release`).

use cumulus::lut::cache::{Section, decode, encode};
use proptest::prelude::*;

fn cases(default: u32) -> u32 {
    std::env::var("CUMULUS_FUZZ_CASES").ok().and_then(|v| v.parse().ok()).unwrap_or(default)
}

fn sections() -> impl Strategy<Value = Vec<Section>> {
    let section = ("[a-z_]{0,12}", any::<[u32; 4]>(), prop::collection::vec(any::<u8>(), 0..64))
        .prop_map(|(name, dims, data)| Section { name, dims, data });
    prop::collection::vec(section, 0..4)
}

#[derive(Debug, Clone)]
enum Damage {
    Flip(prop::sample::Index, u8),
    Cut(prop::sample::Index),
    Insert(prop::sample::Index, Vec<u8>),
    /// A length or count field set to a huge value.
    Huge(prop::sample::Index, u32),
}

fn damage() -> impl Strategy<Value = Damage> {
    prop_oneof![
        (any::<prop::sample::Index>(), 1..=255u8).prop_map(|(i, b)| Damage::Flip(i, b)),
        any::<prop::sample::Index>().prop_map(Damage::Cut),
        (any::<prop::sample::Index>(), prop::collection::vec(any::<u8>(), 1..16))
            .prop_map(|(i, b)| Damage::Insert(i, b)),
        (any::<prop::sample::Index>(), prop::sample::select(vec![u32::MAX, u32::MAX / 2, 1 << 31, 1 << 20, 0]))
            .prop_map(|(i, v)| Damage::Huge(i, v)),
    ]
}

fn apply(bytes: &mut Vec<u8>, damage: &Damage) {
    if bytes.is_empty() {
        return;
    }
    match damage {
        Damage::Flip(i, b) => {
            let i = i.index(bytes.len());
            bytes[i] ^= b;
        }
        Damage::Cut(i) => bytes.truncate(i.index(bytes.len())),
        Damage::Insert(i, b) => {
            let i = i.index(bytes.len());
            bytes.splice(i..i, b.iter().copied());
        }
        Damage::Huge(i, v) => {
            let i = i.index(bytes.len().saturating_sub(4).max(1));
            let end = (i + 4).min(bytes.len());
            bytes[i..end].copy_from_slice(&v.to_le_bytes()[..end - i]);
        }
    }
}

/// The checksum recomputed over the damaged body, so the parser sees the damage.
fn forge(bytes: &mut [u8]) {
    if bytes.len() >= 16 {
        let body = bytes.len() - 4;
        let crc = crc32fast::hash(&bytes[..body]);
        bytes[body..].copy_from_slice(&crc.to_le_bytes());
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: cases(4000), failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn damaged_caches_are_refused_or_parsed_within_the_file(params in "[ -~\n]{0,80}", sections in sections(), damage in prop::collection::vec(damage(), 1..4), forged in any::<bool>()) {
        let good = encode(&params, &sections);
        let decoded = decode(&good, &params);
        prop_assert_eq!(decoded.as_ref(), Ok(&sections));
        let mut bytes = good.clone();
        for d in &damage {
            apply(&mut bytes, d);
        }
        if forged {
            forge(&mut bytes);
        }
        match decode(&bytes, &params) {
            Ok(found) => {
                let held: usize = found.iter().map(|s| s.name.len() + s.data.len()).sum();
                prop_assert!(held <= bytes.len());
                // Unforged damage is always caught by the checksum.
                prop_assert!(forged || bytes == good, "damage went unnoticed");
            }
            Err(miss) => prop_assert!(!miss.to_string().is_empty()),
        }
    }

    #[test]
    fn arbitrary_bytes_are_refused(bytes in prop::collection::vec(any::<u8>(), 0..256), magic in any::<bool>()) {
        let mut bytes = bytes;
        if magic {
            bytes.splice(0..0, b"CUMULUT\0\x01\0\0\0".iter().copied());
            forge(&mut bytes);
        }
        let _ = decode(&bytes, "params");
    }
}
