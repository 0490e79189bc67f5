//! The methods by name, as the CLI and the Python package spell them, and
//! the choice of their networks from the weights store: a world's own
//! network, else the general one.

use super::MethodSpec;
use crate::net::qnet::HostNet;
use crate::net::store::WeightsStore;
use crate::world::World;
use anyhow::bail;
use objsearch_core::nn::Variant;
use objsearch_core::policy::{BbumsWeights, Method};
use std::sync::Arc;

/// A method by name: a baseline, or BBDPS with the int8 or the float
/// network of a variant.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum MethodName {
    /// Random Walk Search.
    #[value(name = "rws")]
    Rws,
    /// Progressive Cluster Sweep Search.
    #[value(name = "pcss")]
    Pcss,
    /// Bayesian Belief-Utility Maximisation Search, the stronger reading
    /// (min-max normalisation of `H̄`, `p̄`, `d̄`).
    #[value(name = "bbums")]
    Bbums,
    /// BBUMS with ratio normalisation (`H̄` as is, `p̄`, `d̄` over their max).
    #[value(name = "bbums-ratio")]
    BbumsRatio,
    /// BBDPS with `<weights>/<world>.bin` (int8).
    #[value(name = "bbdps")]
    Bbdps,
    /// BBDPS with `<weights>/<world>.float.json`.
    #[value(name = "bbdps-float")]
    BbdpsFloat,
    /// BBDPS with `<weights>/<world>-geodesic5.bin` (int8).
    #[value(name = "bbdps-geodesic5")]
    BbdpsGeodesic5,
    /// BBDPS with `<weights>/<world>-geodesic5.float.json`.
    #[value(name = "bbdps-geodesic5-float")]
    BbdpsGeodesic5Float,
    /// BBDPS with the general network `<weights>/general.bin` (int8),
    /// trained on generated floor plans only.
    #[value(name = "bbdps-general")]
    BbdpsGeneral,
    /// BBDPS with `<weights>/general.float.json`.
    #[value(name = "bbdps-general-float")]
    BbdpsGeneralFloat,
}

impl std::str::FromStr for MethodName {
    type Err = String;
    /// The name as [`MethodName::name`] spells it.
    fn from_str(s: &str) -> Result<Self, String> {
        Self::ALL
            .into_iter()
            .find(|m| m.name() == s)
            .ok_or_else(|| {
                let names: Vec<&str> = Self::ALL.iter().map(|m| m.name()).collect();
                format!(
                    "invalid value '{s}' for method: possible values {}",
                    names.join(", ")
                )
            })
    }
}

impl MethodName {
    /// The baselines eval runs by default (BBDPS joins when weights exist).
    pub const BASELINES: [MethodName; 3] = [MethodName::Rws, MethodName::Pcss, MethodName::Bbums];

    /// Every method.
    pub const ALL: [MethodName; 10] = [
        MethodName::Rws,
        MethodName::Pcss,
        MethodName::Bbums,
        MethodName::BbumsRatio,
        MethodName::Bbdps,
        MethodName::BbdpsFloat,
        MethodName::BbdpsGeodesic5,
        MethodName::BbdpsGeodesic5Float,
        MethodName::BbdpsGeneral,
        MethodName::BbdpsGeneralFloat,
    ];

    /// Whether it runs a float network (which the MCU cannot).
    pub fn is_float(self) -> bool {
        self != self.int8()
    }

    /// The int8 method of the same network (itself when not float).
    pub fn int8(self) -> MethodName {
        match self {
            MethodName::BbdpsFloat => MethodName::Bbdps,
            MethodName::BbdpsGeodesic5Float => MethodName::BbdpsGeodesic5,
            MethodName::BbdpsGeneralFloat => MethodName::BbdpsGeneral,
            m => m,
        }
    }

    /// The name in tables and CSV (the CLI spelling).
    pub fn name(self) -> &'static str {
        match self {
            MethodName::Rws => "rws",
            MethodName::Pcss => "pcss",
            MethodName::Bbums => "bbums",
            MethodName::BbumsRatio => "bbums-ratio",
            MethodName::Bbdps => "bbdps",
            MethodName::BbdpsFloat => "bbdps-float",
            MethodName::BbdpsGeodesic5 => "bbdps-geodesic5",
            MethodName::BbdpsGeodesic5Float => "bbdps-geodesic5-float",
            MethodName::BbdpsGeneral => "bbdps-general",
            MethodName::BbdpsGeneralFloat => "bbdps-general-float",
        }
    }

    /// For BBDPS: the network variant and whether it is the float one.
    pub fn network(self) -> Option<(Variant, bool)> {
        match self {
            MethodName::Rws | MethodName::Pcss | MethodName::Bbums | MethodName::BbumsRatio => None,
            MethodName::Bbdps => Some((Variant::Paper, false)),
            MethodName::BbdpsFloat => Some((Variant::Paper, true)),
            MethodName::BbdpsGeodesic5 => Some((Variant::Geodesic, false)),
            MethodName::BbdpsGeodesic5Float => Some((Variant::Geodesic, true)),
            MethodName::BbdpsGeneral => Some((Variant::Paper, false)),
            MethodName::BbdpsGeneralFloat => Some((Variant::Paper, true)),
        }
    }

    /// Whether this is the general network's method.
    fn general(self) -> bool {
        matches!(
            self,
            MethodName::BbdpsGeneral | MethodName::BbdpsGeneralFloat
        )
    }

    /// The core's policy.
    pub fn method(self) -> Method {
        match self {
            MethodName::Rws => Method::Rws,
            MethodName::Pcss => Method::Pcss,
            MethodName::Bbums | MethodName::BbumsRatio => Method::Bbums,
            _ => Method::Bbdps,
        }
    }

    /// The method with, for BBDPS, each world's network from `store`:
    /// `bbdps` takes the world's own network when there is one, else the
    /// general network; `bbdps-general` always the general one.
    pub fn spec(self, worlds: &[(World, u8)], store: &WeightsStore) -> anyhow::Result<MethodSpec> {
        if self == MethodName::BbumsRatio {
            return Ok(MethodSpec::bbums(self.name(), BbumsWeights::RATIO));
        }
        let Some((variant, float)) = self.network() else {
            return Ok(MethodSpec::plain(self.method()));
        };
        let nets = worlds
            .iter()
            .map(|(w, _)| self.net(w, variant, float, store))
            .collect::<anyhow::Result<Vec<_>>>()?;
        Ok(MethodSpec {
            name: self.name().to_string(),
            method: Method::Bbdps,
            bbums: BbumsWeights::DEFAULT,
            nets,
            external: None,
        })
    }

    /// One world's network (see [`Self::spec`]).
    fn net(
        self,
        w: &World,
        variant: Variant,
        float: bool,
        store: &WeightsStore,
    ) -> anyhow::Result<HostNet> {
        let path = if float {
            store.float_path(w, variant)
        } else {
            store.int8_path(w, variant)
        };
        let general_path = if float {
            store.general_float_path(variant)
        } else {
            store.general_int8_path(variant)
        };
        let general = self.general() || (!store.exists(&path) && store.exists(&general_path));
        if general {
            if !store.exists(&general_path) {
                bail!(
                    "{}: no general network: train it with `scripts/train-general.sh`, or pick another --weights or --method",
                    general_path.display()
                );
            }
            if !self.general() {
                eprintln!(
                    "{} on {}: no {}; using the general network {}",
                    self.name(),
                    w.name,
                    path.display(),
                    general_path.display()
                );
            }
            return Ok(if float {
                HostNet::Float(Arc::new(store.load_general_float(variant)?))
            } else {
                store.general_int8_net(variant)?
            });
        }
        if !store.exists(&path) {
            bail!(
                "{}: no {} network for world {} (weights name {:?}): train one with \
                 `objsearch train --world {}`, or pick another --weights or --method",
                path.display(),
                self.name(),
                w.name,
                w.weights_name,
                w.name
            );
        }
        if self == MethodName::Bbdps {
            eprintln!("{} on {}: {}", self.name(), w.name, path.display());
        }
        Ok(if float {
            HostNet::Float(Arc::new(store.load_float(w, variant)?))
        } else {
            store.int8_net(w, variant)?
        })
    }

    /// The methods `asked`, or (none asked) the baselines plus `bbdps` when
    /// every world has its int8 network or the store the general one.
    pub fn or_defaults(
        asked: Vec<MethodName>,
        worlds: &[(World, u8)],
        store: &WeightsStore,
    ) -> Vec<MethodName> {
        if !asked.is_empty() {
            return asked;
        }
        let mut v = Self::BASELINES.to_vec();
        let general = store.exists(&store.general_int8_path(Variant::Paper));
        if general
            || worlds
                .iter()
                .all(|(w, _)| store.has_int8(w, Variant::Paper))
        {
            v.push(MethodName::Bbdps);
        } else {
            eprintln!(
                "note: no {}/<world>.bin for every world and no general.bin; bbdps left out (run `objsearch train`)",
                store.dir.display()
            );
        }
        v
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::ValueEnum;

    #[test]
    fn method_names_are_the_cli_spellings() {
        assert_eq!(MethodName::value_variants(), &MethodName::ALL[..]);
        for m in MethodName::value_variants() {
            let value = m.to_possible_value().expect("every method is listed");
            assert_eq!(value.get_name(), m.name());
            assert_eq!(m.name().parse::<MethodName>(), Ok(*m));
            assert_eq!(m.network().is_some(), m.method() == Method::Bbdps, "{m:?}");
        }
        for m in MethodName::BASELINES.into_iter().chain([MethodName::Bbdps]) {
            assert_eq!(m.name(), m.method().name());
        }
        let e = "bbdps5".parse::<MethodName>().unwrap_err();
        assert!(e.starts_with("invalid value 'bbdps5' for method"), "{e}");
    }

    #[test]
    fn the_built_in_store_gives_every_method_its_network() {
        let store = WeightsStore::embedded();
        let worlds = [
            (crate::world::office(), 62),
            (crate::world::apartment(), 62),
        ];
        for m in MethodName::ALL {
            let spec = m.spec(&worlds, &store).unwrap();
            assert_eq!(
                spec.nets.len(),
                if m.network().is_some() { 2 } else { 0 },
                "{m:?}"
            );
        }
        assert_eq!(
            MethodName::or_defaults(Vec::new(), &worlds, &store).last(),
            Some(&MethodName::Bbdps)
        );
    }
}
