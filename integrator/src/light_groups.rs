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
    /// Per volume (the scene's instances, in order): the group its emission goes to, or
    /// `None` for the emission AOV. Volumes past the end are in none.
    volumes: Vec<Option<usize>>,
}

impl LightGroups {
    /// By kind: `sky`, `sun` and `lights` (every one of `lights` point and sphere lights).
    pub fn by_kind(lights: usize) -> LightGroups {
        LightGroups {
            names: [SKY, SUN, LIGHTS].map(String::from).to_vec(),
            sky: 0,
            sun: 1,
            lights: vec![2; lights],
            volumes: Vec::new(),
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
            volumes: Vec::new(),
        })
    }

    /// These groups with volume `k`'s emission in group `volumes[k]` (`None`: the emission
    /// AOV). The error says which group is not among them.
    pub fn with_volumes(mut self, volumes: Vec<Option<usize>>) -> Result<LightGroups, String> {
        if let Some(g) = volumes.iter().flatten().find(|&&g| g >= self.names.len()) {
            return Err(format!(
                "a volume's light group {g} is not among the {} groups",
                self.names.len()
            ));
        }
        self.volumes = volumes;
        Ok(self)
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

    /// Volume `k`'s group, or `None` when its emission goes to the emission AOV.
    #[inline]
    pub fn volume(&self, k: usize) -> Option<usize> {
        self.volumes.get(k).copied().flatten()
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
        let v = g.clone().with_volumes(vec![None, Some(2)]).expect("ok");
        assert_eq!(
            (v.volume(0), v.volume(1), v.volume(2)),
            (None, Some(2), None)
        );
        assert_eq!(g.volume(0), None);
        assert!(g.with_volumes(vec![Some(3)]).is_err());
    }
}
