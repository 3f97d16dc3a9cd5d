//! The macro that turns one declaration per effect ([`super::catalogue`]) into everything
//! the project needs of it: the typed parameter struct (with units in its docs), its slot in
//! the node's `effects:` section, its validation against the declared ranges, its catalogue
//! entry (block, node, dampers, ranges for validation, fit and the blind benchmark, whether
//! it separates in a linear fit, the blocks whose replays it changes), and the functions
//! that switch it on with given values, read it back and switch it off.
//!
//! Nothing else in the project matches on an effect's name to do any of these: adding an
//! effect is its declaration plus its equations (in `damper.rs` or `quarter_car.rs`).

/// See the module's notes. The input is a list of sections (one per node whose parameters
/// hold effects), each a list of effects:
///
/// ```text
/// section DamperEffects for crate::params::node::DAMPER {
///     /// doc of the struct
///     name => Struct {
///         block: Damper, dampers: ALL_DAMPERS, acts_on: "...", library: Both,
///         separable: true, drawn: true, footprint: [Damper], check: no_check,
///         definition: "...",
///         parameters { /// doc
///                      key: param("unit", "doc").valid(lo, hi).fit_log(lo, hi), }
///     }
/// }
/// ```
macro_rules! effect_registry {
    (
        $(
            $(#[$section_doc:meta])*
            section $Section:ident for $node:path {
                $(
                    $(#[$doc:meta])*
                    $name:ident => $Ty:ident {
                        block: $block:ident,
                        dampers: $dampers:expr,
                        acts_on: $acts_on:expr,
                        library: $library:ident,
                        separable: $separable:expr,
                        drawn: $drawn:expr,
                        footprint: [$($footprint:ident),* $(,)?],
                        check: $check:expr,
                        definition: $definition:expr,
                        parameters { $( $(#[$pdoc:meta])* $p:ident : $pspec:expr ),* $(,)? } $(,)?
                    }
                )*
            }
        )*
    ) => {
        $(
            $(
                $(#[$doc])*
                #[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
                #[serde(deny_unknown_fields)]
                pub struct $Ty {
                    $( $(#[$pdoc])* pub $p: f64, )*
                    /// Whether the effect acts (true when the key is left out), so that a
                    /// later file can switch off an effect an earlier one set.
                    #[serde(default = "super::enabled_by_default")]
                    pub enabled: bool,
                }

                impl $Ty {
                    /// The effect switched on with these values (in declaration order).
                    #[allow(clippy::new_without_default, clippy::too_many_arguments)]
                    pub const fn new($($p: f64),*) -> Self {
                        $Ty { $($p,)* enabled: true }
                    }

                    /// Its catalogue entry.
                    pub const INFO: super::EffectInfo = super::EffectInfo {
                        name: stringify!($name),
                        block: super::Block::$block,
                        node: $node,
                        dampers: $dampers,
                        acts_on: $acts_on,
                        parameters: &[
                            $( super::EffectParameter { name: stringify!($p), ..$pspec }, )*
                        ],
                        library: super::Library::$library,
                        separable: $separable,
                        drawn: $drawn,
                        footprint: &[$(super::Block::$footprint),*],
                        definition: $definition,
                        ops: super::EffectOps {
                            get: $Ty::get_values,
                            set: $Ty::set_values,
                            clear: $Ty::clear_from,
                        },
                    };

                    /// The parameter values, in declaration order.
                    pub fn values(&self) -> Vec<f64> {
                        vec![$(self.$p),*]
                    }

                    #[allow(unused_mut, unused_variables)]
                    fn from_values(values: &[f64]) -> Self {
                        let mut it = values.iter().copied();
                        $Ty { $($p: it.next().unwrap_or(f64::NAN),)* enabled: true }
                    }

                    fn get_values(sections: &super::EffectSections<'_>) -> Option<Vec<f64>> {
                        <$Section as super::Section>::of(sections)
                            .$name
                            .as_ref()
                            .filter(|e| e.enabled)
                            .map(|e| e.values())
                    }

                    fn set_values(sections: &mut super::EffectSectionsMut<'_>, values: &[f64]) {
                        <$Section as super::Section>::of_mut(sections).$name =
                            Some($Ty::from_values(values));
                    }

                    fn clear_from(sections: &mut super::EffectSectionsMut<'_>) {
                        <$Section as super::Section>::of_mut(sections).$name = None;
                    }
                }
            )*

            $(#[$section_doc])*
            #[derive(Debug, Clone, PartialEq, Default, serde::Serialize, serde::Deserialize)]
            #[serde(deny_unknown_fields)]
            pub struct $Section {
                $(
                    $(#[$doc])*
                    #[serde(default, skip_serializing_if = "Option::is_none")]
                    pub $name: Option<$Ty>,
                )*
            }

            impl $Section {
                /// Whether no effect acts.
                pub fn is_empty(&self) -> bool {
                    self.names().is_empty()
                }

                /// The names of the effects that act, in catalogue order.
                pub fn names(&self) -> Vec<&'static str> {
                    let mut out = Vec::new();
                    $(
                        if self.$name.as_ref().is_some_and(|e| e.enabled) {
                            out.push(stringify!($name));
                        }
                    )*
                    out
                }

                /// Checks every effect set here against its declared ranges, its own
                /// check, and the damper it is meant for (an effect on a part the damper
                /// does not have would silently do nothing).
                pub fn validate_in(&self, context: &super::EffectContext, c: &mut crate::params::Check) {
                    $(
                        if let Some(e) = &self.$name {
                            super::check_declared(&$Ty::INFO, &e.values(), context, c);
                            ($check)(e, context, c);
                        }
                    )*
                }
            }
        )*

        /// Every effect, in declaration order (each section's in turn).
        pub const CATALOGUE: &[super::EffectInfo] = &[ $( $( $Ty::INFO, )* )* ];
    };
}

pub(crate) use effect_registry;
