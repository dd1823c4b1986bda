//! Sharding a batch over a cluster without a coordinator: shard `I` of `N`
//! renders the frames `k` with `k mod N == I`, so the shards of an array
//! job split the frames between them exactly, each knowing only its own
//! index and the count.

use std::fmt;

use crate::error::{Error, Result};

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Shard {
    pub index: u32,
    pub count: u32,
}

impl Default for Shard {
    /// The whole batch.
    fn default() -> Self {
        Shard { index: 0, count: 1 }
    }
}

impl fmt::Display for Shard {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
}

fn bad(place: &str, message: String) -> Error {
    Error::input("--shard", place, message)
}

fn number(what: &str, text: &str) -> Result<u32> {
    text.trim()
        .parse::<u32>()
        .map_err(|_| bad(what, format!("expected a whole number, got {text:?}")))
}

impl Shard {
    pub fn new(index: u32, count: u32) -> Result<Shard> {
        if count == 0 {
            return Err(bad("count", "the shard count must be at least 1".into()));
        }
        if index >= count {
            return Err(bad(
                "index",
                format!("shard index {index} is not below the count {count} (indices start at 0)"),
            ));
        }
        Ok(Shard { index, count })
    }

    /// `I/N`.
    pub fn parse(text: &str) -> Result<Shard> {
        let (i, n) = text
            .split_once('/')
            .ok_or_else(|| bad("value", format!("expected I/N or auto, got {text:?}")))?;
        Shard::new(number("index", i)?, number("count", n)?)
    }

    /// The shard of this task of a Slurm job array
    /// (`SLURM_ARRAY_TASK_ID` less `SLURM_ARRAY_TASK_MIN`, of
    /// `SLURM_ARRAY_TASK_COUNT`) or of a Kubernetes Indexed Job
    /// (`JOB_COMPLETION_INDEX`, of `count` or `VKSHADE_SHARD_COUNT`).
    /// `count`, when given, overrides the count the environment gives.
    pub fn from_env(env: impl Fn(&str) -> Option<String>, count: Option<u32>) -> Result<Shard> {
        let read = |name: &str| -> Result<Option<u32>> {
            env(name)
                .filter(|v| !v.trim().is_empty())
                .map(|v| number(name, &v))
                .transpose()
        };
        if let Some(id) = read("SLURM_ARRAY_TASK_ID")? {
            let min = read("SLURM_ARRAY_TASK_MIN")?.unwrap_or(0);
            let n = match count.or(read("SLURM_ARRAY_TASK_COUNT")?) {
                Some(n) => n,
                None => {
                    return Err(bad(
                        "auto",
                        "SLURM_ARRAY_TASK_ID is set but SLURM_ARRAY_TASK_COUNT is not; give --shard-count".into(),
                    ));
                }
            };
            let index = id.checked_sub(min).ok_or_else(|| {
                bad(
                    "auto",
                    format!("SLURM_ARRAY_TASK_ID {id} is below SLURM_ARRAY_TASK_MIN {min}"),
                )
            })?;
            return Shard::new(index, n);
        }
        if let Some(index) = read("JOB_COMPLETION_INDEX")? {
            let n = match count.or(read("VKSHADE_SHARD_COUNT")?) {
                Some(n) => n,
                None => {
                    return Err(bad(
                        "auto",
                        "JOB_COMPLETION_INDEX is set but the count is not known; give --shard-count \
                         or set VKSHADE_SHARD_COUNT to the Job's completions"
                            .into(),
                    ));
                }
            };
            return Shard::new(index, n);
        }
        Err(bad(
            "auto",
            "neither SLURM_ARRAY_TASK_ID (a Slurm job array) nor JOB_COMPLETION_INDEX \
             (a Kubernetes Indexed Job) is set"
                .into(),
        ))
    }

    /// Whether frame `k` is this shard's.
    pub fn includes(&self, k: usize) -> bool {
        k % self.count as usize == self.index as usize
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shards_cover_every_frame_exactly_once() {
        for frames in [0usize, 1, 7, 100, 101] {
            for n in 1..=9u32 {
                let mut owners = vec![0u32; frames];
                for i in 0..n {
                    let s = Shard::new(i, n).unwrap();
                    for (k, o) in owners.iter_mut().enumerate() {
                        *o += u32::from(s.includes(k));
                    }
                }
                assert!(
                    owners.iter().all(|&o| o == 1),
                    "{frames} frames, {n} shards"
                );
            }
        }
    }

    #[test]
    fn parse_and_reject() {
        assert_eq!(Shard::parse("2/5").unwrap(), Shard { index: 2, count: 5 });
        for bad in ["5/5", "1/0", "x/3", "3", "-1/3", "1/2/3"] {
            assert!(Shard::parse(bad).is_err(), "{bad}");
        }
    }

    fn env<'a>(vars: &'a [(&'a str, &'a str)]) -> impl Fn(&str) -> Option<String> + 'a {
        move |name| {
            vars.iter()
                .find(|(k, _)| *k == name)
                .map(|(_, v)| v.to_string())
        }
    }

    #[test]
    fn slurm_and_kubernetes_environments() {
        let slurm = [
            ("SLURM_ARRAY_TASK_ID", "3"),
            ("SLURM_ARRAY_TASK_COUNT", "4"),
        ];
        assert_eq!(
            Shard::from_env(env(&slurm), None).unwrap(),
            Shard::new(3, 4).unwrap()
        );
        // --array=1-4: ids 1..=4 map to shards 0..=3.
        let from_one = [
            ("SLURM_ARRAY_TASK_ID", "4"),
            ("SLURM_ARRAY_TASK_MIN", "1"),
            ("SLURM_ARRAY_TASK_COUNT", "4"),
        ];
        assert_eq!(
            Shard::from_env(env(&from_one), None).unwrap(),
            Shard::new(3, 4).unwrap()
        );
        let k8s = [("JOB_COMPLETION_INDEX", "2")];
        assert_eq!(
            Shard::from_env(env(&k8s), Some(8)).unwrap(),
            Shard::new(2, 8).unwrap()
        );
        assert!(Shard::from_env(env(&k8s), None).is_err());
        let k8s_env = [("JOB_COMPLETION_INDEX", "2"), ("VKSHADE_SHARD_COUNT", "3")];
        assert_eq!(
            Shard::from_env(env(&k8s_env), None).unwrap(),
            Shard::new(2, 3).unwrap()
        );
        assert!(Shard::from_env(env(&[("JOB_COMPLETION_INDEX", "3")]), Some(3)).is_err());
        assert!(Shard::from_env(env(&[]), Some(3)).is_err());
    }
}
