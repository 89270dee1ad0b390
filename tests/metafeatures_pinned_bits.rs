//! Pins the exact bits of k-NN estimates and full feature vectors, recorded with the first
//! k-d tree (commit b23018b: median split, leaf size 8, one query at a time). The k-th
//! neighbour *distance* of a query does not depend on the tree's layout or on how ties are
//! broken, so any faster tree must reproduce these bits exactly; a changed bit means a
//! distance was summed differently or a floor/dropping rule moved.
//!
//! Regenerate (only for a deliberate change of the estimators' definition) with
//! `TRMETA_PRINT_PINS=1 cargo test --test metafeatures_pinned_bits -- --nocapture`.

use trmeta::batch::Batch;
use trmeta::metafeatures::estimators::{cross_entropy, entropy};
use trmeta::metafeatures::kdtree::KdTree;
use trmeta::metafeatures::{compute, MetafeatureConfig};
use trmeta::rng::Rng;

fn print_mode() -> bool {
    std::env::var_os("TRMETA_PRINT_PINS").is_some()
}

/// Compares bits, or prints them in print mode.
fn check(name: &str, got: &[f64], want: &[u64]) {
    let bits: Vec<u64> = got.iter().map(|x| x.to_bits()).collect();
    if print_mode() {
        let hex: Vec<String> = bits.iter().map(|b| format!("{b:#018x}")).collect();
        println!("{name}: [{}]", hex.join(", "));
        return;
    }
    assert_eq!(bits.len(), want.len(), "{name}: length");
    for (i, (g, w)) in bits.iter().zip(want).enumerate() {
        assert_eq!(
            g,
            w,
            "{name}[{i}]: got {} ({g:#018x}), pinned {} ({w:#018x})",
            f64::from_bits(*g),
            f64::from_bits(*w)
        );
    }
}

/// Gaussian samples, and samples on a coarse grid with a block of exact duplicates (ties
/// everywhere, zero distances hitting the floor).
fn samples(rng: &mut Rng, n: usize, d: usize, tied: bool) -> Vec<f64> {
    if !tied {
        return (0..n * d).map(|_| rng.normal()).collect();
    }
    let mut x: Vec<f64> = (0..n * d).map(|_| rng.below(4) as f64 * 0.5).collect();
    for i in n / 3..n / 3 + n / 6 {
        for j in 0..d {
            x[i * d + j] = x[(n / 3) * d + j];
        }
    }
    x
}

/// H(p), H(q), C(p, q), C(q, p) for k = 1, 4, 7, continuous and tied, for one dimension.
fn estimates(d: usize, seed: u64) -> Vec<f64> {
    let mut rng = Rng::new(seed);
    let mut out = Vec::new();
    for tied in [false, true] {
        let p = samples(&mut rng, 700, d, tied);
        let q: Vec<f64> = samples(&mut rng, 500, d, tied)
            .iter()
            .map(|x| 0.3 + 1.2 * x)
            .collect();
        let (tp, tq) = (KdTree::build(&p, d), KdTree::build(&q, d));
        for k in [1, 4, 7] {
            out.push(entropy(&tp, k, 1e-6));
            out.push(entropy(&tq, k, 1e-6));
            out.push(cross_entropy(&tp, &tq, k, 1e-6));
            out.push(cross_entropy(&tq, &tp, k, 1e-6));
        }
    }
    out
}

/// Bits of [`estimates`] per dimension, recorded with commit b23018b.
const PINS: [(usize, &[u64]); 11] = [
    (
        1,
        &[
            0x3ff61608b44efe2c,
            0x3ff86f8eea26ad6c,
            0x3ff742089fe3bcf4,
            0x3ffa879d076fcdf4,
            0x3ff7232ed9b566e8,
            0x3ff98c6fec483d6c,
            0x3ff7967b83787cac,
            0x3ffa6e7a55441b3c,
            0x3ff6eba18c0c58bc,
            0x3ff985d1b78dad66,
            0x3ff79fb149200820,
            0x3ffa3b103dcc67dc,
            0xc017fb638eca4aa9,
            0xc0195485ca22064e,
            0x40083aa981acdb9e,
            0x400d6307242aea84,
            0xc01f50b8e41f9ffe,
            0xc02054ed8fbbadd2,
            0x3ff31ffdae0461e8,
            0x3ffd70b8f3007fb4,
            0xc020e4182dcb8bbb,
            0xc02190a94b77698e,
            0x3fe2843fa04d0810,
            0x3ff392db1522a1d4,
        ],
    ),
    (
        2,
        &[
            0x40062ce55ca13756,
            0x4009c0776ea163aa,
            0x40079d7bd250bbfe,
            0x400a8acc9dd541e0,
            0x4006e53f6ae31949,
            0x4009b91cc88b40ab,
            0x400768fd75cac6be,
            0x400a0cc60b41856b,
            0x4006b2e23de3052a,
            0x40099e629cc51830,
            0x4007732d0da9708f,
            0x4009d54daed9d4a8,
            0xc0335c0343e3ea51,
            0xc033b24bd2b9d935,
            0x400f99c3502ef021,
            0x40133298320e7664,
            0xc035315899393fa6,
            0xc03587a1280f2e8a,
            0x4000ef18a5844577,
            0x4007ba85b972421c,
            0xc035cf3677171d84,
            0xc036257f05ed0c68,
            0x3ff800536d2aad0e,
            0x4002cb96ca83532c,
        ],
    ),
    (
        3,
        &[
            0x4010e1a5416eb9b2,
            0x40135e80ef9edbfc,
            0x4011e71f1ca0a372,
            0x4013fe1c7e42ac89,
            0x4010ca1406c260da,
            0x4012f4eafb1f5feb,
            0x4011d46e1d4e7c90,
            0x401396b479c126a2,
            0x4010ca7ff51423a8,
            0x4012fb2bc7144607,
            0x4011dbcad645bd6c,
            0x4013673f9a02d10c,
            0xc040719184338b6a,
            0xc040927dfce67bb6,
            0x4011220cadf3ce8a,
            0x401561a15785a01a,
            0xc0413f70dd3a0cba,
            0xc03fc8e0b5a0116c,
            0x4004631aeb31479e,
            0x400c189804609587,
            0xc03cdeab653b0020,
            0xc03164c6f53371bc,
            0x4009ba33a3b89038,
            0x4009df12fcbaef28,
        ],
    ),
    (
        4,
        &[
            0x4016ce8128c1fd22,
            0x40195a1395bd7e9c,
            0x4017a695c95a5110,
            0x4019fec53a0efe01,
            0x401672a168989391,
            0x401944fe87669ef4,
            0x4017cd321aa73f9e,
            0x401995f259fd1b11,
            0x401683c96aee6642,
            0x40194592ed3fbb80,
            0x4017dfea2df44741,
            0x401967065eeb249d,
            0xc0454846d61a7106,
            0xc0434971c516b1a9,
            0x4012c5dc8ef99ddf,
            0x4016cc403a5adede,
            0xc02768bc9e4bdb1c,
            0xc02151063424ea96,
            0x4011f3d91ff79d48,
            0x40136fe1a0079938,
            0xc0155de425b6ee92,
            0xc013b4250826f17c,
            0x40123d2fe92b0748,
            0x401365e75c09070d,
        ],
    ),
    (
        5,
        &[
            0x401cb010b63644d0,
            0x402018f3d9d9f2b8,
            0x401dcd6c78016942,
            0x40204a4073efd569,
            0x401c76935bf2b090,
            0x401ffc57acabadcd,
            0x401e08020bfd74ee,
            0x40200861c3f44c07,
            0x401c72efd9d1a404,
            0x4020071570804840,
            0x401e3074e12b219e,
            0x401fec509a7c1408,
            0xc03d41423bd7ac60,
            0xc036efbe5ceaa318,
            0x4016bb414c7f805b,
            0x401d6506cbe36ac0,
            0xc01fbc42d321852c,
            0xc018d07fe0892af6,
            0x4016b19c146cd6e0,
            0x4019e64e13eb39dd,
            0xc01bb54fd8e65cfe,
            0xc018ce618c0ee1a6,
            0x401655fe11712138,
            0x40193ae99872a2b4,
        ],
    ),
    (
        6,
        &[
            0x4020f329a7ade632,
            0x4022cb8b8a2055da,
            0x4021b4cc0621c988,
            0x40231e60b476e10d,
            0x4020f5127de12ee8,
            0x4022fbc8b770e626,
            0x4021dd29275538f3,
            0x4022f9c9dfd49324,
            0x4020ff0d6c0d5e2e,
            0x4022f6ba91488a17,
            0x4021ee951161a942,
            0x4022eb13f5aee450,
            0xc03110bcea23730f,
            0xc029475af360d8f1,
            0x4019674dfe841d65,
            0x401ff48e9871d1d3,
            0xc020f2a17978018f,
            0xc01e3e033519dca8,
            0x4019495f3d4761c5,
            0x401d8dc9c4b902c4,
            0xc0210eb504042b8b,
            0xc01e70ad00902220,
            0x4019a14ce69e25ed,
            0x401d1add49b13139,
        ],
    ),
    (
        7,
        &[
            0x4023b84e3e4b89dd,
            0x4026c4731cf3e024,
            0x4024fa1edf52123e,
            0x40270f65bd5e001a,
            0x4023ad51d924ddae,
            0x4026e67fbf830818,
            0x402547bbbaf25bc8,
            0x4026c580f142b206,
            0x4023bdf8c2dc21c6,
            0x4027023cf1ba154b,
            0x402566f7ec73b6f6,
            0x4026b64d389c23b1,
            0xc027e53564c8bb67,
            0xc023b600bea05db4,
            0x401e594b2ca5a8f7,
            0x4021be8b6c38957d,
            0xc023f6a5711f4ad4,
            0xc021de6e580e558a,
            0x401fef68c89b8b38,
            0x402139e2bceb37f6,
            0xc023fd4a1748f99e,
            0xc021e88d4f59026d,
            0x40202621b92ba495,
            0x40210a8ace6bf228,
        ],
    ),
    (
        8,
        &[
            0x40270612691e9e58,
            0x4029821db21b834e,
            0x4028192c900e52c2,
            0x4029b7e243ac2481,
            0x4026e2b74dc7beec,
            0x4029a08258546d7a,
            0x40284d6efa251d5d,
            0x40298d0fd0a6a3f2,
            0x4026f594b7af77d7,
            0x4029c06fbb87c28a,
            0x4028725cf3904543,
            0x402982894cbc8ed0,
            0xc02a5c568600fe93,
            0xc0246bfce574e0c1,
            0x4020d9bea8dc4a21,
            0x4023d89a9aa99076,
            0xc02737e69a56d87a,
            0xc024a8421d6b5e4c,
            0x40215302081df3e0,
            0x402319e680128271,
            0xc0271c00cc9e8008,
            0xc024ba6f85c69db6,
            0x4021d907360b8ecc,
            0x4022ffee16450b7d,
        ],
    ),
    (
        9,
        &[
            0x402927c200ef80ce,
            0x402d05d935ae96f6,
            0x402b3b04e38ccf78,
            0x402d2f598fb73bcc,
            0x402970c35ecc12c0,
            0x402d1f9841c32f7a,
            0x402b804afa634d4d,
            0x402cf492640fb699,
            0x402989f06dea7d56,
            0x402d44228f93d298,
            0x402ba6d9ab8bb624,
            0x402cece941be3e3e,
            0xc02af2a5b62f27c1,
            0xc0285e9b241d4bbe,
            0x40235a54defeb2b7,
            0x40270617a72ce2f9,
            0xc02a544b870d5d3a,
            0xc02741d31f2a586e,
            0x4024b2dc74a1dabd,
            0x4026378131e20bf6,
            0xc02a386f9e1c2ed8,
            0xc0274a072f51e4fe,
            0x4024c60fe7677120,
            0x4026002a7712e2ac,
        ],
    ),
    (
        10,
        &[
            0x402c7fce3b019216,
            0x40300ac9dcbcbaf1,
            0x402e45c8c6b09939,
            0x40300ea5afbd71d0,
            0x402cbdd70c0e56e8,
            0x40303dcaadb5cf6e,
            0x402ec39bd8f5ec22,
            0x402ffa0d3149614a,
            0x402cda873769a430,
            0x40305380faa884e4,
            0x402ef618f7d666ee,
            0x4030118954c09614,
            0xc02d565acd14fc3c,
            0xc02a3112599f2b70,
            0x402367d6cf160e9f,
            0x4027c9e2e47cdf1e,
            0xc02d4e10d7524da4,
            0xc029e2a7b98f0aa5,
            0x40266b001198a5c0,
            0x40274115f0e9a90f,
            0xc02d40b3fef57f7a,
            0xc029d786a7b1dcaf,
            0x4026760d29d0df6c,
            0x40278e90bf1186dd,
        ],
    ),
    (
        13,
        &[
            0x4032cc22cce73999,
            0x4035138a361fa6b4,
            0x4033f6913607c7ae,
            0x4035025475affe1a,
            0x4033014031e47989,
            0x403551a39c389ee4,
            0x4034558aa17d6c71,
            0x40350ffd2589ac59,
            0x40331d5887b3c1d6,
            0x40356c494df20c04,
            0x4034827d2528a238,
            0x403521070583ce09,
            0xc033462f5a5df58c,
            0xc0314496b245bdc1,
            0x402d834e48f7c501,
            0x402f0fce0ecaa5fa,
            0xc0331f479d44fcb2,
            0xc0311c664314d4e6,
            0x402de4fdcc54d2a6,
            0x402f117b7f89a4ed,
            0xc0330f138659f41c,
            0xc03109b7576aa4e4,
            0x402e51b5e0b3ff74,
            0x402f5e57f1729bab,
        ],
    ),
];

#[test]
fn knn_estimates_keep_their_pinned_bits_in_every_dimension() {
    for &d in &[1usize, 2, 3, 4, 5, 6, 7, 8, 9, 10, 13] {
        let got = estimates(d, 100 + d as u64);
        let want = PINS.iter().find(|p| p.0 == d).map_or(&[][..], |p| p.1);
        check(&format!("d{d}"), &got, want);
    }
}

/// A Cartpole-shaped batch (obs 4, act 1): a random walk of states, a noisy linear policy
/// whose actions are partly clipped to ±1 (exact duplicates), episodes of 1…40 steps.
fn walk_batch(rng: &mut Rng, n: usize, gain: f64) -> Batch {
    let mut b = Batch {
        obs_dim: 4,
        act_dim: 1,
        horizon: 40,
        gamma: 0.99,
        traj_starts: vec![0],
        ..Batch::default()
    };
    let mut s = [0.0; 4];
    let mut t = 0;
    while b.rewards.len() < n {
        let raw = gain * (s[0] + 2.0 * s[2]) + 0.5 * rng.normal();
        let a = if rng.below(3) == 0 {
            raw.clamp(-1.0, 1.0)
        } else {
            raw
        };
        let next = [
            s[0] + 0.02 * s[1],
            s[1] + 0.1 * a + 0.01 * rng.normal(),
            s[2] + 0.02 * s[3],
            s[3] - 0.1 * a + 0.05 * s[2],
        ];
        b.obs.extend_from_slice(&s);
        b.actions.push(a);
        b.next_obs.extend_from_slice(&next);
        b.rewards.push(1.0);
        b.timesteps.push(t);
        b.terminal.push(false);
        t += 1;
        s = next;
        if t == 1 + rng.below(40) || b.rewards.len() == n {
            b.traj_starts.push(b.rewards.len());
            b.returns.push(t as f64);
            t = 0;
            s = [0.0; 4];
        }
    }
    b
}

/// Bits of the feature vectors below, recorded with commit b23018b.
const PAIR: [u64; 20] = [
    0x405482da0a2ab454,
    0x405203b5cef5d6dc,
    0x40557fa3d9226aa5,
    0x4052d5f1c0a45852,
    0x400f9939def6ca20,
    0x400a477e35d02ec0,
    0x4033fa5e787dd044,
    0x40315598509d5f38,
    0x4034028e932fd764,
    0x4031603155db1894,
    0x3fa06035640e4000,
    0x3fa5320a7b72b800,
    0x4053263b1f2618cd,
    0x40509ea48e583066,
    0x4054075706d9405a,
    0x405148c8a4e91fed,
    0x400c237cf664f1a0,
    0x40054482d21df0e0,
    0x408c200000000000,
    0x413802a200000000,
];

const FIRST: [u64; 20] = [
    0x405482da0a2ab454,
    0x405482da0a2ab454,
    0x405482da0a2ab454,
    0x405482da0a2ab454,
    0x0000000000000000,
    0x0000000000000000,
    0x4033fa5e787dd044,
    0x4033fa5e787dd044,
    0x4033fa5e787dd044,
    0x4033fa5e787dd044,
    0x0000000000000000,
    0x0000000000000000,
    0x4053263b1f2618cd,
    0x4053263b1f2618cd,
    0x4053263b1f2618cd,
    0x4053263b1f2618cd,
    0x0000000000000000,
    0x0000000000000000,
    0x408c200000000000,
    0x413802a200000000,
];

const CAPPED: [u64; 20] = [
    0x4054fcc3ee5a6713,
    0x405716a47bb07770,
    0x405545fb8943be7d,
    0x405788091285f279,
    0x3ff24de6ba55da80,
    0x3ffc5925b55ec240,
    0x4034241a93cd616c,
    0x4036529baefcc4bc,
    0x40340149e8e90b78,
    0x40363af1ccaf9a9c,
    0xbfc16855722afa00,
    0xbfb7a9e24d2a2000,
    0x405381fd839582be,
    0x4055b119b1ef717f,
    0x4053c3e7dcdf49cf,
    0x405619e075e46a48,
    0x3ff07a965271c440,
    0x3ffa31b0fd3e3240,
    0x4087700000000000,
    0x4130e48000000000,
];

#[test]
fn full_feature_vectors_keep_their_pinned_bits() {
    let mut rng = Rng::new(2027);
    let b_prev = walk_batch(&mut rng, 1500, 0.8);
    let b_t = walk_batch(&mut rng, 1800, 1.0);
    let cfg = MetafeatureConfig::default();
    check("pair", &compute(&b_t, Some(&b_prev), &cfg), &PAIR);
    check("first", &compute(&b_t, None, &cfg), &FIRST);
    let capped = MetafeatureConfig {
        k: 6,
        sample_cap: 1000,
        dist_floor: 1e-8,
    };
    check("capped", &compute(&b_prev, Some(&b_t), &capped), &CAPPED);
}
