//! Fuzz target 4: the training checkpoint loader.
//!
//! The input is a checkpoint file's bytes. They are loaded as `train
//! --resume` loads them: UTF-8 text (`files::read_json` reads the file to a
//! string) parsed by `serde_json` into `train::Checkpoint`, then the checks
//! `train::train` applies before it uses a resumed checkpoint (see
//! [`accepted`]): entry points `serde_json::from_str::<train::Checkpoint>`
//! (what `files::read_json` calls) and the public `Checkpoint` fields.
//!
//! Invariants asserted:
//! - no panic, whatever the bytes;
//! - a checkpoint that is accepted can be resumed: both networks have the
//!   configuration's channel count and the architecture's layer shapes, run
//!   a forward pass on a small grid, and the Adam moments have the networks'
//!   parameter shapes (anything else panics later, inside training);
//! - what is accepted saves to a file that is accepted again (`serde_json`
//!   writes a non-finite float as `null`, which does not load back as
//!   `f32`: the fuzzer found that a number beyond `f32`'s range loads as
//!   infinity; `Checkpoint::check` now refuses it), and saving that file
//!   again gives the same text. (Not the same checkpoint after one round:
//!   `serde_json` reads an `f32` through `f64`, so a decimal with many
//!   digits can round twice, to the neighbouring `f32`, on its first load.)

use objsearch_core::nn::{shapes, Variant, LAYERS};
use objsearch_sim::net::qnet::FloatNet;
use objsearch_sim::learn::train::{Adam, Checkpoint, TrainConfig};

/// The checks a checkpoint passes before `train --resume` uses it:
/// `files::read_json` parses it, `Checkpoint::check` checks every shape
/// against the architecture and its configuration, and `train::train`
/// compares its world and channel count with the run's (validated)
/// configuration, so any checkpoint that passes `check` and whose
/// `config.channels` names a variant can be resumed by a run of that world
/// and variant.
pub fn accepted(ck: &Checkpoint) -> bool {
    Variant::from_channels(ck.config.channels).is_some() && ck.check().is_ok()
}

/// Why an accepted network cannot be used, if it cannot.
fn unusable(net: &FloatNet, channels: usize) -> Option<String> {
    if net.channels != channels {
        return Some(format!("{} channels, config has {channels}", net.channels));
    }
    if net.w.len() != LAYERS || net.b.len() != LAYERS {
        return Some(format!(
            "{} weight and {} bias layers",
            net.w.len(),
            net.b.len()
        ));
    }
    for (l, s) in shapes(channels).iter().enumerate() {
        if net.w[l].len() != s.weights() || net.b[l].len() != s.cout {
            return Some(format!(
                "layer {l}: {} weights and {} biases, expected {} and {}",
                net.w[l].len(),
                net.b[l].len(),
                s.weights(),
                s.cout
            ));
        }
    }
    None
}

/// Why the Adam state does not fit the network, if it does not.
fn adam_mismatch(adam: &Adam, net: &FloatNet) -> Option<String> {
    let params: Vec<usize> = net.w.iter().chain(&net.b).map(Vec::len).collect();
    let m: Vec<usize> = adam.m.iter().map(Vec::len).collect();
    let v: Vec<usize> = adam.v.iter().map(Vec::len).collect();
    (m != params || v != params).then(|| {
        format!(
            "Adam moments of {} and {} tensors for {} parameters",
            m.len(),
            v.len(),
            params.len()
        )
    })
}

/// The fuzz target: see the module docs.
pub fn check(data: &[u8]) {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let Ok(ck) = serde_json::from_str::<Checkpoint>(text) else {
        return;
    };
    if !accepted(&ck) {
        return;
    }
    let saved = serde_json::to_string(&ck).expect("a loaded checkpoint serialises");
    let again = match serde_json::from_str::<Checkpoint>(&saved) {
        Ok(again) => again,
        Err(e) => panic!("an accepted checkpoint saves to a file that does not load: {e}"),
    };
    assert!(
        accepted(&again),
        "an accepted checkpoint saves to a refused file"
    );
    let resaved = serde_json::to_string(&again).expect("a loaded checkpoint serialises");
    let third: Checkpoint = serde_json::from_str(&resaved).expect("the saved file loads");
    assert_eq!(
        serde_json::to_string(&third).expect("serialises"),
        resaved,
        "a saved checkpoint changes on every save and load"
    );
    let ch = ck.config.channels;
    for (name, net) in [("online", &ck.online), ("target", &ck.target)] {
        if let Some(why) = unusable(net, ch) {
            panic!("accepted checkpoint with an unusable {name} network: {why}");
        }
        let (w, h) = (3, 2);
        let q = net.forward(&vec![128u8; ch * w * h], w, h, None);
        assert_eq!(q.len(), w * h, "{name} forward pass size");
    }
    if let Some(why) = adam_mismatch(&ck.adam, &ck.online) {
        panic!("accepted checkpoint whose Adam state does not fit: {why}");
    }
}

/// A checkpoint of `config` with zero networks and Adam state.
fn zero_checkpoint(config: TrainConfig) -> Checkpoint {
    let variant = Variant::from_channels(config.channels).expect("seed config is valid");
    let mut net = FloatNet::new(variant, 1);
    for x in net.w.iter_mut().chain(net.b.iter_mut()).flatten() {
        *x = 0.0;
    }
    let zeros = |n: &FloatNet| n.w.iter().chain(&n.b).map(|x| vec![0.0; x.len()]).collect();
    Checkpoint {
        world: "office".into(),
        episode: 250,
        steps: 31,
        transitions: 250,
        syncs: 0,
        adam: Adam {
            m: zeros(&net),
            v: zeros(&net),
            t: 31,
        },
        online: net.clone(),
        target: net,
        curve: vec![(4, 1.0, -3.5, 0.0, None), (8, 0.99, -2.0, 0.5, Some(0.125))],
        wall_s: 1.5,
        config,
    }
}

/// Seed inputs: valid checkpoints of both variants with zero weights, and
/// small ones whose networks are empty, short or of the wrong variant (the
/// cases `train --resume` must refuse), as JSON.
pub fn seeds() -> Vec<(String, Vec<u8>)> {
    // Zeros written as `0`, not `0.0`: the same values in a third fewer
    // bytes, so the fuzzer runs the large valid seeds faster.
    let json = |ck: &Checkpoint| {
        let text = serde_json::to_string(ck).expect("seed serialises");
        text.replace(",0.0", ",0")
            .replace("[0.0", "[0")
            .into_bytes()
    };
    let base = TrainConfig::default();
    let five = TrainConfig {
        channels: 5,
        ..TrainConfig::default()
    };
    let mut out = vec![
        (
            "valid-4ch".to_string(),
            json(&zero_checkpoint(base.clone())),
        ),
        ("valid-5ch".to_string(), json(&zero_checkpoint(five))),
    ];
    let mut small = zero_checkpoint(base.clone());
    let empty = FloatNet {
        channels: 4,
        trained_for: None,
        w: vec![],
        b: vec![],
    };
    small.online = empty.clone();
    small.target = empty;
    small.adam = Adam {
        m: vec![],
        v: vec![],
        t: 0,
    };
    out.push(("empty-nets".into(), json(&small)));
    small.online = FloatNet {
        channels: 5,
        trained_for: None,
        w: vec![vec![0.5; 3]; LAYERS],
        b: vec![vec![0.0; 1]; LAYERS],
    };
    small.target = small.online.clone();
    out.push(("short-layers-5ch".into(), json(&small)));
    small.config.channels = 3;
    out.push(("no-variant".into(), json(&small)));
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn valid_seeds_are_accepted_and_usable() {
        for (name, s) in seeds().into_iter().filter(|(n, _)| n.starts_with("valid")) {
            let ck: Checkpoint = serde_json::from_slice(&s).unwrap();
            assert!(accepted(&ck), "{name}");
            assert_eq!(unusable(&ck.online, ck.config.channels), None, "{name}");
            assert_eq!(adam_mismatch(&ck.adam, &ck.online), None, "{name}");
            check(&s);
        }
    }

    #[test]
    fn short_layers_are_named() {
        let net = FloatNet {
            channels: 4,
            trained_for: None,
            w: vec![vec![0.0; 3]; LAYERS],
            b: vec![vec![0.0; 8]; LAYERS],
        };
        let why = unusable(&net, 4).unwrap();
        assert!(why.starts_with("layer 0: 3 weights"), "{why}");
    }
}
