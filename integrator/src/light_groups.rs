//! Light groups: the AOV each light's part of the radiance goes to. By kind (the sky and
//! map, the sun, the point and sphere lights), or named per light, as Cycles' and Arnold's
//! light groups are: a key, a fill and a rim light each in an AOV of its own.

/// The most groups a scene has (a path sums each group's part in a fixed array).
pub const MAX_LIGHT_GROUPS: usize = 8;

/// The groups by kind, in their AOVs' order: the sky and map, the sun, and the point and
/// sphere lights (what a light that names no group is in).
pub const SKY: &str = "sky";
pub const SUN: &str = "sun";
pub const LIGHTS: &str = "lights";

/// Each group's name (its EXR channels' prefix) and the group of every light: the
/// environment (sky and map), the sun, and each point and sphere light.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct LightGroups {
    names: Vec<String>,
    sky: usize,
    sun: usize,
    lights: Vec<usize>,
}

impl LightGroups {
    /// By kind: `sky`, `sun` and `lights` (every one of `lights` point and sphere lights).
    pub fn by_kind(lights: usize) -> LightGroups {
        LightGroups {
            names: [SKY, SUN, LIGHTS].map(String::from).to_vec(),
            sky: 0,
            sun: 1,
            lights: vec![2; lights],
        }
    }

    /// The groups `names` (distinct, at most [`MAX_LIGHT_GROUPS`]), with the environment in
    /// group `sky`, the sun in `sun` and light `i` in `lights[i]`. The error says what is
    /// wrong.
    pub fn new(
        names: Vec<String>,
        sky: usize,
        sun: usize,
        lights: Vec<usize>,
    ) -> Result<LightGroups, String> {
        if names.is_empty() || names.len() > MAX_LIGHT_GROUPS {
            return Err(format!(
                "{} light groups: 1 to {MAX_LIGHT_GROUPS} are rendered",
                names.len()
            ));
        }
        for (i, n) in names.iter().enumerate() {
            if names[..i].contains(n) {
                return Err(format!("the light group {n:?} is named twice"));
            }
        }
        let n = names.len();
        if sky >= n || sun >= n || lights.iter().any(|&g| g >= n) {
            return Err(format!("a light's group is not among the {n} groups"));
        }
        Ok(LightGroups {
            names,
            sky,
            sun,
            lights,
        })
    }

    /// The groups' names, in the order of their AOVs.
    pub fn names(&self) -> &[String] {
        &self.names
    }

    /// How many groups there are.
    pub fn len(&self) -> usize {
        self.names.len()
    }

    /// Whether there are none (never: a scene has at least one group).
    pub fn is_empty(&self) -> bool {
        self.names.is_empty()
    }

    /// The environment's group.
    #[inline]
    pub fn sky(&self) -> usize {
        self.sky
    }

    /// The sun's group.
    #[inline]
    pub fn sun(&self) -> usize {
        self.sun
    }

    /// Point or sphere light `i`'s group.
    #[inline]
    pub fn light(&self, i: usize) -> usize {
        self.lights[i]
    }

    /// How many lights have a group.
    pub fn lights(&self) -> usize {
        self.lights.len()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn groups_are_distinct_few_and_hold_every_light() {
        let names = |v: &[&str]| v.iter().map(|s| s.to_string()).collect::<Vec<_>>();
        let g = LightGroups::new(names(&["sky", "key", "rim"]), 0, 1, vec![1, 2]).expect("ok");
        assert_eq!((g.sky(), g.sun(), g.light(0), g.light(1)), (0, 1, 1, 2));
        assert!(LightGroups::new(names(&["a", "a"]), 0, 1, vec![]).is_err());
        assert!(LightGroups::new(names(&["a", "b"]), 0, 1, vec![2]).is_err());
        assert!(LightGroups::new(Vec::new(), 0, 0, vec![]).is_err());
        let many: Vec<String> = (0..9).map(|i| format!("g{i}")).collect();
        assert!(LightGroups::new(many, 0, 1, vec![]).is_err());
        assert_eq!(LightGroups::by_kind(2).names(), ["sky", "sun", "lights"]);
    }
}
