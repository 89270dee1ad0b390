//! Pins the exact bits of k-NN estimates and full feature vectors, recorded with the first
//! k-d tree (commit b23018b: median split, leaf size 8, one query at a time). The k-th
//! neighbour *distance* of a query does not depend on the tree's layout or on how ties are
//! broken, so any faster tree must reproduce these bits exactly; a changed bit means a
//! distance was summed differently or a floor/dropping rule moved.
//!
//! The pins are written as shortest round-trip float literals (what `{:?}` prints, which
//! parses back to the same bits) and compared with `to_bits()`, so −0.0 is not 0.0 and a
//! moved last bit fails. Regenerate them (only for a deliberate change of the estimators'
//! definition) with
//! `TRMETA_PRINT_PINS=1 cargo test --release --test metafeatures_pinned_bits -- --nocapture`,
//! which prints the constants below as Rust source.

use trmeta::batch::Batch;
use trmeta::metafeatures::estimators::{cross_entropy, entropy};
use trmeta::metafeatures::kdtree::KdTree;
use trmeta::metafeatures::{compute, Estimator, MetafeatureConfig, COUNT, NAMES};
use trmeta::rng::Rng;

fn print_mode() -> bool {
    std::env::var_os("TRMETA_PRINT_PINS").is_some()
}

/// `x` as Rust source of exactly its bits: the shortest round-trip literal (`{:?}`, which
/// keeps the sign of −0.0), a named constant for ±∞ and the default NaN, and the bit pattern
/// for any other NaN (whose payload no literal can spell).
fn literal(x: f64) -> String {
    if x.is_nan() && x.to_bits() != f64::NAN.to_bits() {
        format!("f64::from_bits({:#018x})", x.to_bits())
    } else if x.is_nan() {
        "f64::NAN".to_string()
    } else if x == f64::INFINITY {
        "f64::INFINITY".to_string()
    } else if x == f64::NEG_INFINITY {
        "f64::NEG_INFINITY".to_string()
    } else {
        format!("{x:?}")
    }
}

/// Asserts `got` equals the pinned `want` bit for bit, listing every value that moved.
fn assert_bits(name: &str, got: &[f64], want: &[f64]) {
    assert_eq!(got.len(), want.len(), "{name}: length");
    let mut report = String::new();
    for (i, (&g, &w)) in got.iter().zip(want).enumerate() {
        if g.to_bits() != w.to_bits() {
            report += &format!(
                "{name}[{i}]: got {}, pinned {} (moved by {:e})\n",
                literal(g),
                literal(w),
                g - w
            );
        }
    }
    assert!(report.is_empty(), "{report}");
}

#[test]
fn pin_literals_parse_back_to_the_same_bits() {
    for x in [
        1.0,
        0.1,
        -0.0,
        0.0,
        1e-7,
        -2.5e16,
        f64::MIN_POSITIVE,
        5e-324,
        f64::MAX,
        1.0 + f64::EPSILON,
        std::f64::consts::PI,
    ] {
        let text = literal(x);
        let back: f64 = text.parse().unwrap_or_else(|e| panic!("{text}: {e}"));
        assert_eq!(back.to_bits(), x.to_bits(), "{x:e} printed as {text}");
    }
    assert_eq!(literal(-0.0), "-0.0");
    assert_eq!(literal(f64::INFINITY), "f64::INFINITY");
    assert_eq!(literal(f64::NEG_INFINITY), "f64::NEG_INFINITY");
    assert_eq!(literal(f64::NAN), "f64::NAN");
    let other_nan = f64::from_bits(0xfff8_0000_0000_0001);
    assert_eq!(literal(other_nan), "f64::from_bits(0xfff8000000000001)");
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

/// For continuous then tied samples, k = 1, 4, 7: the row [H(p), H(q), C(p, q), C(q, p)].
fn estimates(d: usize, seed: u64) -> Vec<[f64; 4]> {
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
            out.push([
                entropy(&tp, k, 1e-6),
                entropy(&tq, k, 1e-6),
                cross_entropy(&tp, &tq, k, 1e-6),
                cross_entropy(&tq, &tp, k, 1e-6),
            ]);
        }
    }
    out
}

/// Prints [`PINS`] as Rust source, from the estimates of each dimension.
fn print_pins(all: &[(usize, Vec<[f64; 4]>)]) {
    println!("#[rustfmt::skip]");
    println!("const PINS: [(usize, [[f64; 4]; 6]); {}] = [", all.len());
    for (d, rows) in all {
        println!("    (\n        {d},\n        [");
        for (i, row) in rows.iter().enumerate() {
            if i % 3 == 0 {
                let kind = if i == 0 { "continuous" } else { "tied" };
                println!("            // {kind} samples, k = 1, 4, 7");
            }
            let row: Vec<String> = row.iter().map(|&x| literal(x)).collect();
            println!("            [{}],", row.join(", "));
        }
        println!("        ],\n    ),");
    }
    println!("];");
}

/// [`estimates`] per dimension, recorded with commit b23018b: rows k = 1, 4, 7 on continuous
/// samples, then on tied ones; columns H(p), H(q), C(p, q), C(q, p). Not reformatted, so that
/// each row stays one line.
#[rustfmt::skip]
const PINS: [(usize, [[f64; 4]; 6]); 11] = [
    (
        1,
        [
            // continuous samples, k = 1, 4, 7
            [1.3803793948462824, 1.5272359034086902, 1.4536215062797142, 1.6581087389466775],
            [1.4460896019212957, 1.5967864255688609, 1.4742388854572637, 1.6519721346573553],
            [1.4325271101602501, 1.5951707048469301, 1.4764874321413188, 1.6394197858812651],
            // tied samples, k = 1, 4, 7
            [-5.99549697026911, -6.332541616751383, 3.0286436205746687, 3.6733534646603534],
            [-7.828830303602443, -8.165874950084717, 1.1953102872413357, 1.8400201313270204],
            [-8.44549697026911, -8.782541616751384, 0.5786436205746686, 1.2233534646603532],
        ],
    ),
    (
        2,
        [
            // continuous samples, k = 1, 4, 7
            [2.7719218479823367, 3.2189777987482175, 2.95189632710344, 3.3177730875688525],
            [2.8619373655848546, 3.2153869311806225, 2.9262646868235995, 3.2562371138926003],
            [2.8373455843835886, 3.202336525692793, 2.931238276227368, 3.229152074835458],
            // tied samples, k = 1, 4, 7
            [-19.359424822944053, -19.696469469426308, 3.950079561645922, 4.799408704884261],
            [-21.192758156277385, -21.52980280275964, 2.116746228312589, 2.966075371550927],
            [-21.809424822944052, -22.146469469426307, 1.5000795616459217, 2.34940870488426],
        ],
    ),
    (
        3,
        [
            // continuous samples, k = 1, 4, 7
            [4.220356962569371, 4.842288726874354, 4.475704619698137, 4.9981555679506835],
            [4.197342019666587, 4.739177631177863, 4.457451303401413, 4.89717283479118],
            [4.197753743509487, 4.745284185993575, 4.46464094925555, 4.850828558370505],
            // tied samples, k = 1, 4, 7
            [-32.887253308456664, -33.14446984533372, 4.283251493459497, 5.345342032938811],
            [-34.495631841034495, -31.784678794459452, 2.548391187135123, 3.512008699605477],
            [-28.86980278673593, -17.39366085535015, 3.2159188070964113, 3.2339229340122024],
        ],
    ),
    (
        4,
        [
            // continuous samples, k = 1, 4, 7
            [5.701664578285348, 6.3379653355511, 5.912680765283099, 6.498799235501338],
            [5.611943849861647, 6.317377200735553, 5.9503864445286165, 6.39643231017432],
            [5.628698035050151, 6.317943293585699, 5.9686667614312805, 6.350610240079871],
            // tied samples, k = 1, 4, 7
            [-42.564661753569496, -38.57378448112588, 4.69322417639293, 5.699463760181713],
            [-11.7045640437696, -8.65825045538558, 4.4881329531556915, 4.859259129012848],
            [-5.341690625467566, -4.925922515274916, 4.5597530777466275, 4.849515379000661],
        ],
    ),
    (
        5,
        [
            // continuous samples, k = 1, 4, 7
            [7.171938750326447, 8.048735435347552, 7.450609088026171, 8.145022986437384],
            [7.115796505630115, 7.9964282016548625, 7.507820308060429, 8.016370891162309],
            [7.112243083401157, 8.01383544507928, 7.547320860154654, 7.980776227782378],
            // tied samples, k = 1, 4, 7
            [-29.25491689696753, -22.936498458179898, 5.682866282732074, 7.348658738856727],
            [-7.933848666115676, -6.2036128123970595, 5.673446959631946, 6.474907218200738],
            [-6.927062405643708, -6.2015439876635465, 5.583977005510228, 6.30753172111206],
        ],
    ),
    (
        6,
        [
            // continuous samples, k = 1, 4, 7
            [8.474927177408151, 9.397548977324664, 8.85311907923166, 9.559331550132379],
            [8.478656705606639, 9.491765720874422, 8.931954602387554, 9.487868303965634],
            [8.498149277335951, 9.481892147164258, 8.965981047793893, 9.45913665542517],
            // tied samples, k = 1, 4, 7
            [-17.065382608084345, -12.639365773746677, 6.350883461774491, 7.988825208613394],
            [-8.473888202571088, -7.560559110358703, 6.321652371866041, 7.388464998047031],
            [-8.528724790104908, -7.610034951016615, 6.407519915964696, 7.276234771194418],
        ],
    ),
    (
        7,
        [
            // continuous samples, k = 1, 4, 7
            [9.859971949311268, 11.383690743226971, 10.488516787308182, 11.530073087429674],
            [9.83851507735275, 11.450193390603133, 10.640104143223553, 11.385749377624062],
            [9.871038522121022, 11.504371217694503, 10.701110257268265, 11.35605790048598],
            // tied samples, k = 1, 4, 7
            [-11.94767298651068, -9.855474431110316, 7.587200830088697, 8.872157461077899],
            [-9.981730971402989, -8.93443560767152, 7.983798155301706, 8.61305799838372],
            [-9.994705894144143, -8.954203109374442, 8.074476038529875, 8.520590258290284],
        ],
    ),
    (
        8,
        [
            // continuous samples, k = 1, 4, 7
            [11.51185921190988, 12.754132810457715, 12.049168111561247, 12.859148134959698],
            [11.442804747231513, 12.813494453722104, 12.151237313299754, 12.775511284200523],
            [11.4796502496428, 12.87585245163179, 12.223365413056518, 12.754953763978307],
            // tied samples, k = 1, 4, 7
            [-13.180347621556654, -10.210913820760085, 8.42528274239618, 9.923054536055343],
            [-11.609181235409995, -10.328629416805732, 8.662124875694587, 9.550586702594247],
            [-11.55469359812561, -10.364132099623799, 8.923883141432633, 9.499863334587412],
        ],
    ),
    (
        9,
        [
            // continuous samples, k = 1, 4, 7
            [12.577652005420898, 14.511422803461283, 13.615271674097798, 14.592480174176579],
            [12.72024055710915, 14.561708502842283, 13.750572037336179, 14.477679373663067],
            [12.769412455438822, 14.633076178354983, 13.825879441074967, 14.462717108223952],
            // tied samples, k = 1, 4, 7
            [-13.473920529609929, -12.184777382446438, 9.676428764906957, 11.511899208287547],
            [-13.16463872945916, -11.628563856047744, 10.34933819270861, 11.10840755352363],
            [-13.110226574840837, -11.644586066004646, 10.386840087296662, 11.00032398324523],
        ],
    ),
    (
        10,
        [
            // continuous samples, k = 1, 4, 7
            [14.249620288793306, 16.042142673565596, 15.136297425324857, 16.05721567511665],
            [14.370781304121422, 16.241373879325174, 15.382048397083114, 15.988381900985264],
            [14.426812869687723, 16.326186815397605, 15.480659241602066, 16.068501755731702],
            // tied samples, k = 1, 4, 7
            [-14.668661507426911, -13.095843125038044, 9.702810737078208, 11.894309177630529],
            [-14.652472237393177, -12.942685888968592, 11.208984899409984, 11.627120522044178],
            [-14.626373259990704, -12.920949211560893, 11.230569178340112, 11.778448077096465],
        ],
    ),
    (
        13,
        [
            // continuous samples, k = 1, 4, 7
            [18.797406012011923, 21.07632768891081, 19.963153244876302, 21.009101253001155],
            [19.004885786323516, 21.3189027441248, 20.33414658844089, 21.062456461059217],
            [19.114632111917523, 21.422993537515154, 20.509722063465432, 21.129013390234864],
            // tied samples, k = 1, 4, 7
            [-19.27416004938054, -17.26792444422404, 14.756456642384821, 15.530868971097323],
            [-19.122186498014976, -17.110935394845818, 14.947248826364852, 15.534145341446186],
            [-19.05889167495853, -17.03795381883255, 15.15959074208488, 15.68426470302605],
        ],
    ),
];

#[test]
fn knn_estimates_keep_their_pinned_bits_in_every_dimension() {
    let got: Vec<(usize, Vec<[f64; 4]>)> = PINS
        .iter()
        .map(|&(d, _)| (d, estimates(d, 100 + d as u64)))
        .collect();
    if print_mode() {
        print_pins(&got);
        return;
    }
    for ((d, got), (_, want)) in got.iter().zip(&PINS) {
        assert_bits(&format!("d{d}"), got.as_flattened(), want.as_flattened());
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

/// Prints a feature vector as a constant, one feature per line with its name.
fn print_features(name: &str, phi: &[f64; COUNT]) {
    println!("const {name}: [f64; COUNT] = [");
    for (x, feature) in phi.iter().zip(NAMES) {
        println!("    {}, // {feature}", literal(*x));
    }
    println!("];");
}

/// φ of (b_t, b_prev) with the default config, recorded with commit b23018b.
const PAIR: [f64; COUNT] = [
    82.04455808801987,   // h_s_t
    72.05797170646423,   // h_s_prev
    85.99437549935335,   // c_s_t_prev
    75.34288040208165,   // c_s_prev_t
    3.949817411333484,   // kl_s_t_prev
    3.2849086956174176,  // kl_s_prev_t
    19.978004008022495,  // h_a_given_s_t
    17.334355390950094,  // h_a_given_s_prev
    20.009988021068594,  // c_a_given_s_t_prev
    17.375752798071133,  // c_a_given_s_prev_t
    0.03198401304609888, // kl_a_given_s_t_prev
    0.04139740712103901, // kl_a_given_s_prev_t
    76.59735850067518,   // h_next_given_sa_t
    66.47879370319569,   // h_next_given_sa_prev
    80.11468669143633,   // c_next_given_sa_t_prev
    69.13724634901128,   // c_next_given_sa_prev_t
    3.517328190761148,   // kl_next_given_sa_t_prev
    2.6584526458155864,  // kl_next_given_sa_prev_t
    900.0,               // return_mean
    1573538.0,           // return_var
];

/// φ of b_t as a session's first step (no previous batch), recorded with commit b23018b.
const FIRST: [f64; COUNT] = [
    82.04455808801987,  // h_s_t
    82.04455808801987,  // h_s_prev
    82.04455808801987,  // c_s_t_prev
    82.04455808801987,  // c_s_prev_t
    0.0,                // kl_s_t_prev
    0.0,                // kl_s_prev_t
    19.978004008022495, // h_a_given_s_t
    19.978004008022495, // h_a_given_s_prev
    19.978004008022495, // c_a_given_s_t_prev
    19.978004008022495, // c_a_given_s_prev_t
    0.0,                // kl_a_given_s_t_prev
    0.0,                // kl_a_given_s_prev_t
    76.59735850067518,  // h_next_given_sa_t
    76.59735850067518,  // h_next_given_sa_prev
    76.59735850067518,  // c_next_given_sa_t_prev
    76.59735850067518,  // c_next_given_sa_prev_t
    0.0,                // kl_next_given_sa_t_prev
    0.0,                // kl_next_given_sa_prev_t
    900.0,              // return_mean
    1573538.0,          // return_var
];

/// φ of (b_prev, b_t) with k = 6, both batches thinned to 1000 samples and a 1e-8 floor,
/// recorded with commit b23018b.
const CAPPED: [f64; COUNT] = [
    83.94945868328459,    // h_s_t
    92.35378925545751,    // h_s_prev
    85.09347755065569,    // c_s_t_prev
    94.12555373268869,    // c_s_prev_t
    1.144018867371102,    // kl_s_t_prev
    1.771764477231173,    // kl_s_prev_t
    20.141030538217294,   // h_a_given_s_t
    22.32268804236513,    // h_a_given_s_prev
    20.00503402413912,    // c_a_given_s_t_prev
    22.230252068397576,   // c_a_given_s_prev_t
    -0.13599651407817248, // kl_a_given_s_t_prev
    -0.09243597396755376, // kl_a_given_s_prev_t
    78.03109826660781,    // h_next_given_sa_t
    86.76719330199374,    // h_next_given_sa_prev
    79.0610267811346,     // c_next_given_sa_t_prev
    88.40432498270195,    // c_next_given_sa_prev_t
    1.0299285145267874,   // kl_next_given_sa_t_prev
    1.6371316807082081,   // kl_next_given_sa_prev_t
    750.0,                // return_mean
    1107072.0,            // return_var
];

/// The feature vectors of `estimator` on the walk batches — a pair, a first step, and the
/// pair reversed with k = 6, a cap of 1000 and a 1e-8 floor — against their pins (or printed).
fn check_vectors(estimator: Estimator, pins: [(&str, &[f64; COUNT]); 3]) {
    let mut rng = Rng::new(2027);
    let b_prev = walk_batch(&mut rng, 1500, 0.8);
    let b_t = walk_batch(&mut rng, 1800, 1.0);
    let cfg = MetafeatureConfig {
        estimator,
        ..MetafeatureConfig::default()
    };
    let capped = MetafeatureConfig {
        estimator,
        k: 6,
        sample_cap: 1000,
        dist_floor: 1e-8,
    };
    let got = [
        compute(&b_t, Some(&b_prev), &cfg),
        compute(&b_t, None, &cfg),
        compute(&b_prev, Some(&b_t), &capped),
    ];
    for ((name, want), got) in pins.into_iter().zip(got) {
        if print_mode() {
            print_features(name, &got);
        } else {
            assert_bits(name, &got, want);
        }
    }
}

#[test]
fn full_feature_vectors_keep_their_pinned_bits() {
    check_vectors(
        Estimator::Knn,
        [("PAIR", &PAIR), ("FIRST", &FIRST), ("CAPPED", &CAPPED)],
    );
}

/// The `ksg` vectors of the same batches (commit after 5f486a3, recorded on an AVX-512 AMD
/// EPYC): the estimator's kd-tree searches, radius counts, affine normalisation and digamma
/// sums are plain scalar code, so these bits hold on every x86-64 CPU; `.ci/determinism.sh`
/// runs this test binary under `qemu-x86_64 -cpu Nehalem` to show it.
const PAIR_KSG: [f64; COUNT] = [
    82.04455808801987,  // h_s_t
    72.05797170646423,  // h_s_prev
    85.99437549935335,  // c_s_t_prev
    75.34288040208165,  // c_s_prev_t
    3.949817411333484,  // kl_s_t_prev
    3.2849086956174176, // kl_s_prev_t
    21.991686573082916, // h_a_given_s_t
    20.058096004868986, // h_a_given_s_prev
    22.85943521203366,  // c_a_given_s_t_prev
    21.10272864860714,  // c_a_given_s_prev_t
    0.8677486389507436, // kl_a_given_s_t_prev
    1.0446326437381543, // kl_a_given_s_prev_t
    12.12555069736392,  // h_next_given_sa_t
    4.032108299321145,  // h_next_given_sa_prev
    15.20745579726659,  // c_next_given_sa_t_prev
    8.097582796238413,  // c_next_given_sa_prev_t
    3.08190509990267,   // kl_next_given_sa_t_prev
    4.065474496917268,  // kl_next_given_sa_prev_t
    900.0,              // return_mean
    1573538.0,          // return_var
];
const FIRST_KSG: [f64; COUNT] = [
    82.04455808801987,  // h_s_t
    82.04455808801987,  // h_s_prev
    82.04455808801987,  // c_s_t_prev
    82.04455808801987,  // c_s_prev_t
    0.0,                // kl_s_t_prev
    0.0,                // kl_s_prev_t
    21.991487049746027, // h_a_given_s_t
    21.991487049746027, // h_a_given_s_prev
    21.991487049746027, // c_a_given_s_t_prev
    21.991487049746027, // c_a_given_s_prev_t
    0.0,                // kl_a_given_s_t_prev
    0.0,                // kl_a_given_s_prev_t
    12.10907720814781,  // h_next_given_sa_t
    12.10907720814781,  // h_next_given_sa_prev
    12.10907720814781,  // c_next_given_sa_t_prev
    12.10907720814781,  // c_next_given_sa_prev_t
    0.0,                // kl_next_given_sa_t_prev
    0.0,                // kl_next_given_sa_prev_t
    900.0,              // return_mean
    1573538.0,          // return_var
];
const CAPPED_KSG: [f64; COUNT] = [
    83.94945868328459,  // h_s_t
    92.35378925545751,  // h_s_prev
    85.09347755065569,  // c_s_t_prev
    94.12555373268869,  // c_s_prev_t
    1.144018867371102,  // kl_s_t_prev
    1.771764477231173,  // kl_s_prev_t
    23.30378512137417,  // h_a_given_s_t
    24.726162425576796, // h_a_given_s_prev
    23.82233765502623,  // c_a_given_s_t_prev
    25.23429262000253,  // c_a_given_s_prev_t
    0.5185525336520627, // kl_a_given_s_t_prev
    0.5081301944257355, // kl_a_given_s_prev_t
    15.659400228554489, // h_next_given_sa_t
    22.037286866189774, // h_next_given_sa_prev
    17.59950830826147,  // c_next_given_sa_t_prev
    23.897593151870574, // c_next_given_sa_prev_t
    1.940108079706981,  // kl_next_given_sa_t_prev
    1.8603062856807995, // kl_next_given_sa_prev_t
    750.0,              // return_mean
    1107072.0,          // return_var
];

#[test]
fn ksg_feature_vectors_keep_their_pinned_bits() {
    check_vectors(
        Estimator::Ksg,
        [
            ("PAIR_KSG", &PAIR_KSG),
            ("FIRST_KSG", &FIRST_KSG),
            ("CAPPED_KSG", &CAPPED_KSG),
        ],
    );
}
