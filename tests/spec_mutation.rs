//! Bounded fuzzing of the spec loader: random byte edits of every valid spec (and of
//! `--set` arguments) never panic; an edit the loader accepts still round-trips through
//! the canonical TOML.

use trmeta::rng::Rng;
use trmeta::spec::parse_str;

/// Bytes that matter to TOML and to the specs, plus digits and letters.
const ALPHABET: &[u8] = b"[]{}=\",.'#\n\r\t _-+eE0123456789abcxyzuni\\";

fn mutate(text: &[u8], rng: &mut Rng) -> Vec<u8> {
    let mut b = text.to_vec();
    let edits = 1 + rng.below(3);
    for _ in 0..edits {
        if b.is_empty() {
            b.push(b'x');
        }
        let at = rng.below(b.len());
        match rng.below(5) {
            0 => b[at] = ALPHABET[rng.below(ALPHABET.len())],
            1 => {
                b.remove(at);
            }
            2 => b.insert(at, ALPHABET[rng.below(ALPHABET.len())]),
            // Any byte, including invalid UTF-8 (read lossily, as a file could be).
            3 => b[at] = (rng.next_u64() & 0xff) as u8,
            _ => {
                // Duplicate a short run (repeats keys, brackets, lines).
                let len = 1 + rng.below(20.min(b.len() - at));
                let run: Vec<u8> = b[at..at + len].to_vec();
                for (k, x) in run.into_iter().enumerate() {
                    b.insert(at + len + k, x);
                }
            }
        }
    }
    b
}

#[test]
fn random_byte_edits_of_every_spec_never_panic() {
    let mut accepted = 0usize;
    let mut rejected = 0usize;
    for (k, name) in ["elikoeidis", "minigolf", "cartpole"].iter().enumerate() {
        let path = format!("{}/specs/{name}.toml", env!("CARGO_MANIFEST_DIR"));
        let text = std::fs::read(&path).expect("readable");
        let mut rng = Rng::new(0x5eed_0000 + k as u64);
        for i in 0..300 {
            let bytes = mutate(&text, &mut rng);
            let mutated = String::from_utf8_lossy(&bytes);
            let profile = match i % 3 {
                0 => None,
                1 => Some("smoke"),
                _ => Some("ci"),
            };
            match parse_str(&mutated, "mutated.toml", profile, &[]) {
                Ok(s) => {
                    accepted += 1;
                    let canonical = s.canonical_toml();
                    let back =
                        parse_str(&canonical, "canonical.toml", None, &[]).unwrap_or_else(|e| {
                            panic!("accepted edit does not round-trip:\n{e}\n{canonical}")
                        });
                    assert_eq!(back, s);
                }
                Err(e) => {
                    rejected += 1;
                    assert!(!e.diagnostics.is_empty());
                    let _ = e.to_string();
                }
            }
        }
    }
    // Both outcomes occur: the edits neither all hit comments nor all break the file.
    assert!(
        accepted > 0 && rejected > 0,
        "accepted {accepted}, rejected {rejected}"
    );
}

#[test]
fn random_set_arguments_never_panic() {
    let text = std::fs::read_to_string(format!(
        "{}/specs/minigolf.toml",
        env!("CARGO_MANIFEST_DIR")
    ))
    .expect("readable");
    let seeds = [
        "test.runs=5",
        "fqi.horizon=[1,3]",
        "env.task.friction={uniform=[0.1,0.15]}",
        "meta.grid={count=5}",
        "meta.lambda={uniform=[0.01,1]}",
    ];
    let mut rng = Rng::new(0x5e7);
    for i in 0..300 {
        let arg = seeds[i % seeds.len()].as_bytes();
        let bytes = mutate(arg, &mut rng);
        let set = String::from_utf8_lossy(&bytes).into_owned();
        let r = parse_str(&text, "minigolf.toml", Some("smoke"), &[set]);
        if let Err(e) = r {
            let _ = e.to_string();
        }
    }
}
