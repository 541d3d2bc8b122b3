#!/usr/bin/env python3
"""Writes mdn-core/src/signed/rfc8032.rs: the five Ed25519 test vectors of
RFC 8032, section 7.1 (TEST 1, 2, 3, 1024 and SHA(abc)), each first checked
against OpenSSL through the `cryptography` package (key pair from the secret
key, and the deterministic signature).

Run: python3 -m venv /tmp/v && /tmp/v/bin/pip install cryptography &&
     /tmp/v/bin/python scripts/rfc8032_vectors.py > mdn-core/src/signed/rfc8032.rs
"""
import hashlib
import sys

from cryptography.hazmat.primitives import serialization
from cryptography.hazmat.primitives.asymmetric.ed25519 import Ed25519PrivateKey

# RFC 8032 section 7.1: (name, secret key, public key, message, signature), hex.
TEST_1024_MESSAGE = (
    "08b8b2b733424243760fe426a4b54908632110a66c2f6591eabd3345e3e4eb98fa6e264bf09efe12ee50f8f54e9f77b1e355f6c505"
    "44e23fb1433ddf73be84d879de7c0046dc4996d9e773f4bc9efe5738829adb26c81b37c93a1b270b20329d658675fc6ea534e0810a"
    "4432826bf58c941efb65d57a338bbd2e26640f89ffbc1a858efcb8550ee3a5e1998bd177e93a7363c344fe6b199ee5d02e82d522c4"
    "feba15452f80288a821a579116ec6dad2b3b310da903401aa62100ab5d1a36553e06203b33890cc9b832f79ef80560ccb9a39ce767"
    "967ed628c6ad573cb116dbefefd75499da96bd68a8a97b928a8bbc103b6621fcde2beca1231d206be6cd9ec7aff6f6c94fcd7204ed"
    "3455c68c83f4a41da4af2b74ef5c53f1d8ac70bdcb7ed185ce81bd84359d44254d95629e9855a94a7c1958d1f8ada5d0532ed8a5aa"
    "3fb2d17ba70eb6248e594e1a2297acbbb39d502f1a8c6eb6f1ce22b3de1a1f40cc24554119a831a9aad6079cad88425de6bde1a918"
    "7ebb6092cf67bf2b13fd65f27088d78b7e883c8759d2c4f5c65adb7553878ad575f9fad878e80a0c9ba63bcbcc2732e69485bbc9c9"
    "0bfbd62481d9089beccf80cfe2df16a2cf65bd92dd597b0707e0917af48bbb75fed413d238f5555a7a569d80c3414a8d0859dc65a4"
    "6128bab27af87a71314f318c782b23ebfe808b82b0ce26401d2e22f04d83d1255dc51addd3b75a2b1ae0784504df543af8969be3ea"
    "7082ff7fc9888c144da2af58429ec96031dbcad3dad9af0dcbaaaf268cb8fcffead94f3c7ca495e056a9b47acdb751fb73e666c6c6"
    "55ade8297297d07ad1ba5e43f1bca32301651339e22904cc8c42f58c30c04aafdb038dda0847dd988dcda6f3bfd15c4b4c4525004a"
    "a06eeff8ca61783aacec57fb3d1f92b0fe2fd1a85f6724517b65e614ad6808d6f6ee34dff7310fdc82aebfd904b01e1dc54b2927094"
    "b2db68d6f903b68401adebf5a7e08d78ff4ef5d63653a65040cf9bfd4aca7984a74d37145986780fc0b16ac451649de6188a7dbdf1"
    "91f64b5fc5e2ab47b57f7f7276cd419c17a3ca8e1b939ae49e488acba6b965610b5480109c8b17b80e1b7b750dfc7598d5d5011fd2"
    "dcc5600a32ef5b52a1ecc820e308aa342721aac0943bf6686b64b2579376504ccc493d97e6aed3fb0f9cd71a43dd497f01f17c0e2cb"
    "3797aa2a2f256656168e6c496afc5fb93246f6b1116398a346f1a641f3b041e989f7914f90cc2c7fff357876e506b50d334ba77c22"
    "5bc307ba537152f3f1610e4eafe595f6d9d90d11faa933a15ef1369546868a7f3a45a96768d40fd9d03412c091c6315cf4fde7cb68"
    "606937380db2eaaa707b4c4185c32eddcdd306705e4dc1ffc872eeee475a64dfac86aba41c0618983f8741c5ef68d3a101e8a3b8ca"
    "c60c905c15fc910840b94c00a0b9d0"
)
VECTORS = [
    ("TEST 1", "9d61b19deffd5a60ba844af492ec2cc44449c5697b326919703bac031cae7f60",
     "d75a980182b10ab7d54bfed3c964073a0ee172f3daa62325af021a68f707511a", "",
     "e5564300c360ac729086e2cc806e828a84877f1eb8e5d974d873e065224901555fb8821590a33bacc61e39701cf9b46bd25bf5f0595bbe24655141438e7a100b"),
    ("TEST 2", "4ccd089b28ff96da9db6c346ec114e0f5b8a319f35aba624da8cf6ed4fb8a6fb",
     "3d4017c3e843895a92b70aa74d1b7ebc9c982ccf2ec4968cc0cd55f12af4660c", "72",
     "92a009a9f0d4cab8720e820b5f642540a2b27b5416503f8fb3762223ebdb69da085ac1e43e15996e458f3613d0f11d8c387b2eaeb4302aeeb00d291612bb0c00"),
    ("TEST 3", "c5aa8df43f9f837bedb7442f31dcb7b166d38535076f094b85ce3a2e0b4458f7",
     "fc51cd8e6218a1a38da47ed00230f0580816ed13ba3303ac5deb911548908025", "af82",
     "6291d657deec24024827e69c3abe01a30ce548a284743a445e3680d7db5ac3ac18ff9b538d16f290ae67f760984dc6594a7c15e9716ed28dc027beceea1ec40a"),
    ("TEST 1024", "f5e5767cf153319517630f226876b86c8160cc583bc013744c6bf255f5cc0ee5",
     "278117fc144c72340f67d0f2316e8386ceffbf2b2428c9c51fef7c597f1d426e", TEST_1024_MESSAGE,
     "0aab4c900501b3e24d7cdf4663326a3a87df5e4843b2cbdb67cbf6e460fec350aa5371b1508f9f4528ecea23c436d94b5e8fcd4f681e30a6ac00a9704a188a03"),
    ("TEST SHA(abc)", "833fe62409237b9d62ec77587520911e9a759cec1d19755b7da901b96dca3d42",
     "ec172b93ad5e563bf4932c70e1245034c35467ef2efd4d64ebf819683467e2bf", hashlib.sha512(b"abc").hexdigest(),
     "dc2a4459e7369633a52b1bf277839a00201009a3efbf3ecb69bea2186c26b58909351fc9ac90b3ecfdfbc7c66431e0303dca179c138ac17ad9bef1177331a704"),
]


def rust_bytes(hex_string, indent):
    b = bytes.fromhex(hex_string)
    lines = []
    for i in range(0, len(b), 16):
        lines.append(indent + " ".join(f"0x{x:02x}," for x in b[i:i + 16]))
    return "\n".join(lines)


def main():
    for name, sk, pk, msg, sig in VECTORS:
        key = Ed25519PrivateKey.from_private_bytes(bytes.fromhex(sk))
        public = key.public_key().public_bytes(serialization.Encoding.Raw, serialization.PublicFormat.Raw)
        if public.hex() != pk or key.sign(bytes.fromhex(msg)).hex() != sig:
            sys.exit(f"{name}: OpenSSL does not reproduce the vector")
    out = [
        "//! RFC 8032, section 7.1: the five Ed25519 test vectors (TEST 1, 2, 3,",
        "//! 1024 and SHA(abc)), each checked against OpenSSL when written.",
        "//! Generated by `scripts/rfc8032_vectors.py`; do not edit. A table for",
        "//! checks on any target (mdn-core's tests, the Cortex-M firmware).",
        "",
        "/// One test vector: the key pair, a message and its signature.",
        "#[derive(Clone, Copy, Debug)]",
        "pub struct Rfc8032Vector {",
        "    /// The RFC's name of the test.",
        "    pub name: &'static str,",
        "    /// The 32-byte secret key (the seed).",
        "    pub secret_key: [u8; 32],",
        "    /// Its public key.",
        "    pub public_key: [u8; 32],",
        "    /// The message signed.",
        "    pub message: &'static [u8],",
        "    /// Its signature `R ‖ S`.",
        "    pub signature: [u8; 64],",
        "}",
        "",
        "/// The vectors, in the RFC's order.",
        f"pub const RFC8032_VECTORS: [Rfc8032Vector; {len(VECTORS)}] = [",
    ]
    for name, sk, pk, msg, sig in VECTORS:
        out.append("    Rfc8032Vector {")
        out.append(f'        name: "{name}",')
        for field, value in (("secret_key", sk), ("public_key", pk)):
            out.append(f"        {field}: [\n{rust_bytes(value, ' ' * 12)}\n        ],")
        if msg:
            out.append(f"        message: &[\n{rust_bytes(msg, ' ' * 12)}\n        ],")
        else:
            out.append("        message: &[],")
        out.append(f"        signature: [\n{rust_bytes(sig, ' ' * 12)}\n        ],")
        out.append("    },")
    out.append("];")
    print("\n".join(out))


if __name__ == "__main__":
    main()
