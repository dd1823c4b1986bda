//! Sharding a batch over a cluster without a coordinator: shard `I` of `N`
//! renders the frames `k` with `k mod N == I`, so the shards of an array
//! job split the frames between them exactly, each knowing only its own
//! index and the count.

use std::fmt;

use vkshade::{Error, Result};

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

    /// The shard of this task of a Slurm job array or a Kubernetes Indexed
    /// Job, from its environment (`env`), with the count `count` given by
    /// `--shard-count` (or `VKSHADE_SHARD_COUNT`), if any. Any array whose
    /// tasks cannot be mapped to distinct shards is an error, so that no
    /// form of array leaves frames unrendered without one (docs/batch.md):
    ///
    /// * Slurm without a count: task `(ID − MIN) / STEP` of
    ///   `SLURM_ARRAY_TASK_COUNT`, for any regular range (`--array=1-8`,
    ///   `--array=0-20:4`); a list that is not one (`--array=0,1,5`, which
    ///   Slurm reports as MIN 0, MAX 5, STEP 1, COUNT 3) is refused.
    /// * Slurm with a count `N`: the task ID is the shard index, from 0
    ///   to `N − 1`, so that any part of the array can be submitted (or
    ///   resubmitted) on its own: `sbatch --array=2` re-runs shard 2 of N.
    /// * Kubernetes: `JOB_COMPLETION_INDEX` of the count.
    pub fn from_env(env: impl Fn(&str) -> Option<String>, count: Option<u32>) -> Result<Shard> {
        let read = |name: &str| -> Result<Option<u32>> {
            env(name)
                .filter(|v| !v.trim().is_empty())
                .map(|v| number(name, &v))
                .transpose()
        };
        let count = match count {
            Some(n) => Some(n),
            None => read("VKSHADE_SHARD_COUNT")?,
        };
        if let Some(id) = read("SLURM_ARRAY_TASK_ID")? {
            return match count {
                Some(n) => slurm_with_count(id, read("SLURM_ARRAY_TASK_MAX")?, n),
                None => slurm_array(
                    id,
                    read("SLURM_ARRAY_TASK_MIN")?,
                    read("SLURM_ARRAY_TASK_MAX")?,
                    read("SLURM_ARRAY_TASK_STEP")?,
                    read("SLURM_ARRAY_TASK_COUNT")?,
                ),
            };
        }
        if let Some(index) = read("JOB_COMPLETION_INDEX")? {
            let Some(n) = count else {
                return Err(bad(
                    "auto",
                    "JOB_COMPLETION_INDEX is set but the count is not known; give --shard-count \
                     or set VKSHADE_SHARD_COUNT to the Job's completions"
                        .into(),
                ));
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

/// A Slurm array task without an explicit count: its place in the array's
/// range of IDs.
fn slurm_array(
    id: u32,
    min: Option<u32>,
    max: Option<u32>,
    step: Option<u32>,
    count: Option<u32>,
) -> Result<Shard> {
    let Some(count) = count else {
        return Err(bad(
            "auto",
            "SLURM_ARRAY_TASK_ID is set but SLURM_ARRAY_TASK_COUNT is not; give --shard-count"
                .into(),
        ));
    };
    let min = min.unwrap_or(0);
    let step = step.unwrap_or(1).max(1);
    let offset = id.checked_sub(min).ok_or_else(|| {
        bad(
            "auto",
            format!("SLURM_ARRAY_TASK_ID {id} is below SLURM_ARRAY_TASK_MIN {min}"),
        )
    })?;
    let max = max.unwrap_or(min + (count.max(1) - 1) * step);
    let span = max.checked_sub(min).unwrap_or(u32::MAX);
    if span % step != 0 || span / step + 1 != count || offset % step != 0 {
        return Err(bad(
            "auto",
            format!(
                "the array's task IDs are not a regular range (SLURM_ARRAY_TASK_MIN {min}, \
                 _MAX {max}, _STEP {step}, _COUNT {count}), so they cannot be mapped to shards: \
                 submit a range (--array=0-7 or --array=0-14:2), or give the count with \
                 --shard-count N, which makes each task ID its shard index"
            ),
        ));
    }
    Shard::new(offset / step, count)
}

/// A Slurm array task with an explicit count `n`: the task ID is the shard
/// index, so every task of the array must have an ID below `n`.
fn slurm_with_count(id: u32, max: Option<u32>, n: u32) -> Result<Shard> {
    let highest = max.unwrap_or(id).max(id);
    if highest >= n {
        return Err(bad(
            "auto",
            format!(
                "with --shard-count {n} (or VKSHADE_SHARD_COUNT) the Slurm task IDs are the \
                 shard indices, 0 to {}, but this array goes up to {highest}: submit \
                 --array=0-{} (or a part of it)",
                n.saturating_sub(1),
                n.saturating_sub(1)
            ),
        ));
    }
    Shard::new(id, n)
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

    /// The environment Slurm 22.05 gives each task of `--array=SPEC`, as
    /// read off a real cluster: (ID, MIN, MAX, STEP, COUNT).
    fn slurm_tasks(ids: &[u32], min: u32, max: u32, step: u32) -> Vec<Vec<(String, String)>> {
        ids.iter()
            .map(|id| {
                [
                    ("SLURM_ARRAY_TASK_ID", *id),
                    ("SLURM_ARRAY_TASK_MIN", min),
                    ("SLURM_ARRAY_TASK_MAX", max),
                    ("SLURM_ARRAY_TASK_STEP", step),
                    ("SLURM_ARRAY_TASK_COUNT", ids.len() as u32),
                ]
                .iter()
                .map(|(k, v)| (k.to_string(), v.to_string()))
                .collect()
            })
            .collect()
    }

    fn shards_of(tasks: &[Vec<(String, String)>], count: Option<u32>) -> Vec<Result<Shard>> {
        tasks
            .iter()
            .map(|vars| {
                Shard::from_env(
                    |name| vars.iter().find(|(k, _)| k == name).map(|(_, v)| v.clone()),
                    count,
                )
            })
            .collect()
    }

    /// Every task gets a distinct shard of the same count, and together
    /// they cover every frame.
    fn covers(shards: &[Result<Shard>]) -> bool {
        let shards: Vec<Shard> = shards.iter().map(|s| *s.as_ref().unwrap()).collect();
        let n = shards[0].count;
        let mut indices: Vec<u32> = shards.iter().map(|s| s.index).collect();
        indices.sort();
        shards.iter().all(|s| s.count == n) && indices == (0..n).collect::<Vec<_>>()
    }

    #[test]
    fn every_regular_slurm_range_maps_its_tasks_to_distinct_shards() {
        // --array=0-7, 1-3, 1-5:2 (tasks 1, 3, 5), 0-20:4, 3-3, 0-6%2.
        for (ids, min, max, step) in [
            (vec![0, 1, 2, 3, 4, 5, 6, 7], 0, 7, 1),
            (vec![1, 2, 3], 1, 3, 1),
            (vec![1, 3, 5], 1, 5, 2),
            (vec![0, 4, 8, 12, 16, 20], 0, 20, 4),
            (vec![3], 3, 3, 1),
            (vec![0, 1, 2, 3, 4, 5, 6], 0, 6, 1),
        ] {
            let shards = shards_of(&slurm_tasks(&ids, min, max, step), None);
            assert!(covers(&shards), "{ids:?}: {shards:?}");
        }
        // Task 3 of --array=1-5:2 is shard 1 of 3 (it was 2 of 3, and
        // task 5 failed, leaving frames 1, 4, 7 and 10 unrendered).
        let stepped = shards_of(&slurm_tasks(&[1, 3, 5], 1, 5, 2), None);
        assert_eq!(*stepped[1].as_ref().unwrap(), Shard::new(1, 3).unwrap());
        assert_eq!(*stepped[2].as_ref().unwrap(), Shard::new(2, 3).unwrap());
    }

    #[test]
    fn a_slurm_list_that_is_not_a_range_fails_every_task() {
        // --array=0,1,5: Slurm 22.05 says MIN 0, MAX 5, STEP 1, COUNT 3.
        // --array=1,3,5 says MIN 1, MAX 5, STEP 1, COUNT 3.
        for (ids, min, max) in [(vec![0, 1, 5], 0, 5), (vec![1, 3, 5], 1, 5)] {
            for s in shards_of(&slurm_tasks(&ids, min, max, 1), None) {
                let e = s.unwrap_err().to_string();
                assert!(e.contains("not a regular range"), "{e}");
                assert!(e.contains("--shard-count"), "says what to use instead: {e}");
            }
        }
    }

    #[test]
    fn with_a_count_slurm_task_ids_are_shard_indices_so_one_task_can_be_rerun() {
        // The whole array with the count: the same shards as without.
        let whole = shards_of(&slurm_tasks(&[0, 1, 2], 0, 2, 1), Some(3));
        assert!(covers(&whole));
        // `sbatch --array=2` after task 2 of 0-2 failed: COUNT is 1, so
        // without the count it would take every frame; with it, shard 2/3.
        let again = shards_of(&slurm_tasks(&[2], 2, 2, 1), Some(3));
        assert_eq!(*again[0].as_ref().unwrap(), Shard::new(2, 3).unwrap());
        let alone = shards_of(&slurm_tasks(&[2], 2, 2, 1), None);
        assert_eq!(*alone[0].as_ref().unwrap(), Shard::new(0, 1).unwrap());
        // VKSHADE_SHARD_COUNT does the same as --shard-count.
        let mut vars = slurm_tasks(&[2], 2, 2, 1).remove(0);
        vars.push(("VKSHADE_SHARD_COUNT".into(), "3".into()));
        assert_eq!(
            shards_of(&[vars], None)[0].as_ref().unwrap(),
            &Shard::new(2, 3).unwrap()
        );
        // A 1-based array with the count fails in every task, before any
        // frame (its task 3 would be past the count, and shard 0 lost).
        for s in shards_of(&slurm_tasks(&[1, 2, 3], 1, 3, 1), Some(3)) {
            let e = s.unwrap_err().to_string();
            assert!(e.contains("shard indices, 0 to 2"), "{e}");
        }
    }
}
