//! Blob round trip and rejection of corrupted bytes.
#![allow(clippy::needless_range_loop)] // index loops mirror the formulas

use mdn_core::blob::{self, Blob, Dims, Metadata, ModelKind, Note, Section};
use mdn_core::{BlobError, Dim, Field, Network, NetworkParts};
use proptest::prelude::*;

type Small = Network<3, 8, 6, 3, 2>;

fn parts(values: &[f32], threshold: Option<f32>, seed: u64) -> Box<NetworkParts<3, 8, 6, 3, 2>> {
    let mut p = Box::new(NetworkParts::zeroed());
    let mut it = values.iter().cycle().copied();
    for w in [p.w1_tiled.as_flattened_mut(), p.w2_tiled.as_flattened_mut(), p.logit_w_tiled.as_flattened_mut()] {
        w.iter_mut().for_each(|v| *v = it.next().unwrap());
    }
    p.mean_w_tiled.as_flattened_mut().as_flattened_mut().iter_mut().for_each(|v| *v = it.next().unwrap());
    p.var_b.as_flattened_mut().iter_mut().for_each(|v| *v = it.next().unwrap());
    p.input_std = [0.5, 2.0, 1e-8];
    p.output_mean = [1.0, -1.0];
    p.sigma_max = 5.0;
    p.safe_threshold = threshold;
    p.meta = Metadata { kind: ModelKind::Mdn, seed, data_hash: seed.rotate_left(17), note: Note::new("proptest ✓") };
    p
}

fn network(values: &[f32], threshold: Option<f32>, seed: u64) -> Box<Small> {
    Box::new(Small::from_parts(*parts(values, threshold, seed)).unwrap())
}

/// The payload of `p`, in blob order.
fn payload(p: &NetworkParts<3, 8, 6, 3, 2>) -> Vec<f32> {
    let mut v = [&p.input_mean[..], &p.input_std, &p.output_mean, &p.output_std].concat();
    v.extend(p.w1_tiled.as_flattened());
    v.extend(p.b1);
    v.extend(p.w2_tiled.as_flattened());
    v.extend(p.b2);
    v.extend(p.logit_w_tiled.as_flattened());
    v.extend(p.logit_b);
    v.extend(p.mean_w_tiled.as_flattened().as_flattened());
    v.extend(p.mean_b.as_flattened());
    v.extend(p.var_w_tiled.as_flattened().as_flattened());
    v.extend(p.var_b.as_flattened());
    v
}

fn encode(net: &Small) -> Vec<u8> {
    let mut buf = vec![0u8; net.blob_len().unwrap()];
    assert_eq!(net.write_blob(&mut buf).unwrap(), buf.len());
    buf
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    #[test]
    fn round_trip_is_identity(
        values in prop::collection::vec(-100.0f32..100.0, 1..64),
        threshold in prop::option::of(-10.0f32..10.0),
        seed in any::<u64>(),
    ) {
        let net = network(&values, threshold, seed);
        let bytes = encode(&net);
        let mut back = Box::new(Small::zeroed());
        back.load_into(&bytes).unwrap();
        prop_assert_eq!(&*back, &*net);
        prop_assert_eq!(encode(&back), bytes);
    }

    #[test]
    fn truncations_and_single_bit_flips_are_rejected(values in prop::collection::vec(-1.0f32..1.0, 8), cut in any::<prop::sample::Index>(), bit in any::<prop::sample::Index>()) {
        let bytes = encode(&network(&values, Some(-2.0), 7));
        let mut dst = Box::new(Small::zeroed());
        let cut = cut.index(bytes.len());
        prop_assert!(dst.load_into(&bytes[..cut]).is_err());
        let bit = bit.index(bytes.len() * 8);
        let mut flipped = bytes.clone();
        flipped[bit / 8] ^= 1 << (bit % 8);
        prop_assert!(dst.load_into(&flipped).is_err(), "flip of bit {} accepted", bit);
        prop_assert_eq!(&*dst, &Small::zeroed(), "a rejected blob must not change the destination");
    }
}

#[test]
fn every_truncation_and_every_bit_flip_of_one_blob_is_rejected() {
    let bytes = encode(&network(&[0.25, -0.5, 1.5], Some(-2.0), 42));
    for cut in 0..bytes.len() {
        assert!(Blob::parse(&bytes[..cut]).is_err(), "truncation to {cut} bytes accepted");
    }
    for bit in 0..bytes.len() * 8 {
        let mut b = bytes.clone();
        b[bit / 8] ^= 1 << (bit % 8);
        assert!(Blob::parse(&b).is_err(), "flip of bit {bit} accepted");
    }
}

#[test]
fn errors_name_what_is_wrong() {
    let net = network(&[0.1, 0.2], None, 1);
    let bytes = encode(&net);
    let mut dst = Box::new(Small::zeroed());

    let mut bad = bytes.clone();
    bad[0] = b'X';
    assert_eq!(Blob::parse(&bad).unwrap_err(), BlobError::BadMagic);
    assert!(matches!(Blob::parse(&bytes[..2]), Err(BlobError::Truncated { .. })));
    // Shorter than the magic and not its start: not a blob, not a truncated one.
    assert_eq!(Blob::parse(b"XY").unwrap_err(), BlobError::BadMagic);
    assert!(matches!(Blob::parse(&bytes[..bytes.len() - 1]), Err(BlobError::Truncated { .. })));

    let mut long = bytes.clone();
    long.extend_from_slice(&[0, 0, 0]);
    assert_eq!(Blob::parse(&long).unwrap_err(), BlobError::TrailingBytes { extra: 3 });

    let mut crc = bytes.clone();
    let n = crc.len();
    crc[n - 10] ^= 0x40; // a payload byte
    assert!(matches!(Blob::parse(&crc), Err(BlobError::ChecksumMismatch { .. })));

    // Version: byte 4 is the u16 varint right after the magic.
    let mut v = bytes.clone();
    v[4] = 9;
    assert_eq!(Blob::parse(&v).unwrap_err(), BlobError::UnsupportedVersion { found: 9 });

    let mut other = Box::new(Network::<3, 8, 6, 4, 2>::zeroed());
    assert_eq!(
        other.load_into(&bytes).unwrap_err(),
        BlobError::ShapeMismatch { dim: Dim::Mixtures, expected: 4, found: 3 }
    );
    dst.load_into(&bytes).unwrap();
}

#[test]
fn from_parts_and_the_writer_reject_non_finite_weights_and_bad_fields() {
    let net = network(&[0.1], None, 1);
    let mut buf = vec![0u8; net.blob_len().unwrap()];
    let mut p = parts(&[0.1], None, 1);
    assert_payload_is_the_networks(&net, &p);
    p.b2[3] = f32::NAN;
    let nan_index = 3 + 3 + 2 + 2 + 3 * 8 + 8 + 8 * 6 + 3;
    let e = BlobError::NonFiniteWeight { index: nan_index };
    assert_eq!(Small::from_parts((*p).clone()).unwrap_err(), e, "the same index as the writer's");
    assert_eq!(blob::write(&net.header(), payload(&p), &mut buf).unwrap_err(), e);
    p.b2[3] = 0.0;
    p.sigma_max = 0.0;
    let e = BlobError::InvalidField(Field::SigmaMax { value: 0.0 });
    assert_eq!(Small::from_parts((*p).clone()).unwrap_err(), e);
    let header = blob::Header { sigma_max: 0.0, ..net.header() };
    assert_eq!(blob::write(&header, payload(&p), &mut buf).unwrap_err(), e);
    p.sigma_max = 5.0;
    p.safe_threshold = Some(f32::INFINITY);
    let e = BlobError::InvalidField(Field::SafeThreshold { value: f32::INFINITY });
    assert_eq!(Small::from_parts((*p).clone()).unwrap_err(), e);
    p.safe_threshold = None;
    p.output_std[1] = -1.0;
    let e = Small::from_parts((*p).clone()).unwrap_err();
    assert_eq!(e, BlobError::InvalidField(Field::NormStd { section: Section::OutputStd, index: 1, value: -1.0 }));
    let short = buf.len() - 1;
    assert!(matches!(net.write_blob(&mut buf[..short]), Err(BlobError::BufferTooSmall { .. })));
    // The dynamic writer checks the value count.
    let header = net.header();
    assert!(matches!(blob::write(&header, [1.0f32; 3], &mut buf), Err(BlobError::Truncated { .. })));
}

/// `payload` walks the sections as the network stores them.
fn assert_payload_is_the_networks(net: &Small, p: &NetworkParts<3, 8, 6, 3, 2>) {
    let stored: Vec<f32> = Section::ALL.iter().flat_map(|&s| net.section(s).iter().copied()).collect();
    assert_eq!(stored, payload(p));
}

#[test]
fn non_finite_or_non_positive_std_in_a_blob_is_rejected() {
    // Forge a blob with the dynamic writer, which checks finiteness but not
    // the std sign: the loader must still refuse it.
    let net = network(&[0.3], None, 3);
    let mut values: Vec<f32> = Blob::parse(&encode(&net)).unwrap().values().collect();
    values[3] = -1.0; // input_std[0]
    let header = net.header();
    let mut buf = vec![0u8; blob::encoded_len(&header).unwrap()];
    blob::write(&header, values.iter().copied(), &mut buf).unwrap();
    let e = Blob::parse(&buf).unwrap_err();
    assert_eq!(e, BlobError::InvalidField(Field::NormStd { section: Section::InputStd, index: 0, value: -1.0 }));
    assert!(e.to_string().ends_with("input_std[0] = -1 (a normalisation standard deviation must be > 0)"), "{e}");
    values[3] = 1.0;
    values[3 + 3 + 2] = 0.0; // output_std[0]
    blob::write(&header, values, &mut buf).unwrap();
    let e = Blob::parse(&buf).unwrap_err();
    assert_eq!(e, BlobError::InvalidField(Field::NormStd { section: Section::OutputStd, index: 0, value: 0.0 }));
}

#[test]
fn sections_cover_the_payload() {
    let dims = Small::DIMS;
    let lens = Section::ALL.map(|s| dims.section_len(s).unwrap());
    assert_eq!(lens.iter().sum::<usize>(), dims.payload_len().unwrap());
    let net = network(&[0.5, -0.25], Some(1.0), 9);
    let bytes = encode(&net);
    let blob = Blob::parse(&bytes).unwrap();
    assert_eq!(blob.header().meta.note.as_str(), "proptest ✓");
    for (s, len) in Section::ALL.into_iter().zip(lens) {
        assert_eq!(net.section(s).len(), len, "section {s}");
        assert_eq!(blob.section(s).collect::<Vec<_>>(), net.section(s), "section {s}");
    }
    let all: Vec<f32> = Section::ALL.iter().flat_map(|&s| net.section(s).iter().copied()).collect();
    assert_eq!(blob.values().collect::<Vec<_>>(), all);
}

#[test]
fn a_refused_header_field_is_named_with_its_range_and_its_stored_value() {
    let mut bytes = encode(&network(&[0.2], None, 4));
    // Bytes 5..10 are the varint dimensions 3, 8, 6, 3, 2: make K 5000 (varint 0x88 0x27).
    assert_eq!(&bytes[5..10], &[3, 8, 6, 3, 2]);
    bytes.splice(8..9, [0x88, 0x27]);
    let e = Blob::parse(&bytes).unwrap_err();
    let dims = Dims { mixtures: 5000, ..Small::DIMS };
    assert_eq!(e, BlobError::InvalidField(Field::Dimensions(dims)));
    assert_eq!(
        e.to_string(),
        "blob value out of range: dimensions input 3, hidden 8 and 6, K 5000, D 2 (each must be 1 to 4096)"
    );
    // σ_max is the f32 after the magic, version, five dimensions and activation.
    let mut bytes = encode(&network(&[0.2], None, 4));
    bytes[11..15].copy_from_slice(&(-1.5f32).to_le_bytes());
    let e = Blob::parse(&bytes).unwrap_err();
    assert_eq!(e.to_string(), "blob value out of range: sigma_max -1.5 (must be finite and > 0)");
}

/// The header's ranges hold at their edges: a dimension of 1 or exactly
/// `MAX_DIM` and a note of exactly `NOTE_CAPACITY` bytes are accepted, 0,
/// `MAX_DIM + 1` and one byte more are refused; every model kind written reads
/// back as that kind.
#[test]
fn header_ranges_hold_at_their_edges_and_every_kind_reads_back() {
    for d in [1, blob::MAX_DIM] {
        let dims = Dims { mixtures: d, input: d, ..Small::DIMS };
        assert!(dims.section_len(Section::InputMean).is_some(), "dimension {d} must be accepted");
    }
    for d in [0, blob::MAX_DIM + 1] {
        let dims = Dims { mixtures: d, ..Small::DIMS };
        assert_eq!(dims.section_len(Section::InputMean), None, "dimension {d} must be refused");
    }
    let net = network(&[0.5, -0.25], Some(1.0), 9);
    let values: Vec<f32> = Blob::parse(&encode(&net)).unwrap().values().collect();
    let mut header = net.header();
    for kind in [ModelKind::Untrained, ModelKind::Mdn, ModelKind::DensityNet, ModelKind::RegNet, ModelKind::McDropout] {
        header.meta.kind = kind;
        let mut buf = vec![0u8; blob::encoded_len(&header).unwrap()];
        blob::write(&header, values.iter().copied(), &mut buf).unwrap();
        assert_eq!(Blob::parse(&buf).unwrap().header().meta.kind, kind);
    }
    header.meta.note = Note { len: blob::NOTE_CAPACITY as u8, bytes: [b'n'; blob::NOTE_CAPACITY] };
    let mut buf = vec![0u8; blob::encoded_len(&header).unwrap()];
    blob::write(&header, values.iter().copied(), &mut buf).unwrap();
    assert_eq!(Blob::parse(&buf).unwrap().header().meta.note.as_str(), "n".repeat(blob::NOTE_CAPACITY));
    header.meta.note.len += 1;
    let e = blob::encoded_len(&header).and_then(|n| blob::write(&header, values.iter().copied(), &mut vec![0u8; n]));
    assert_eq!(e, Err(BlobError::InvalidField(Field::Note { len: blob::NOTE_CAPACITY as u8 + 1 })));
}
