//! `vkshade batch --shard auto` on a real Slurm: munged, slurmctld and
//! slurmd started here on 127.0.0.1 from a private configuration in a
//! scratch folder, and `examples/slurm/frames.sbatch` submitted as the docs
//! say. A range array covers the manifest once, a resubmission renders
//! nothing, a stepped array covers it too, a list that is not a range fails
//! every task before any frame, and a task cancelled mid-run says what it
//! wrote, then renders only its missing frames when resubmitted alone.
//!
//! It needs Debian's `slurm-wlm` and `munge` (`.ci/run` installs them) and
//! root (slurmd runs jobs as their users). Where Slurm cannot be started the
//! test says why, and fails when `CI=true`, else skips. It stops exactly
//! the processes it started, by PID, also when it fails.

mod common;

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

/// The daemons of a one-node cluster, stopped when dropped.
struct Cluster {
    dir: tempfile::TempDir,
    conf: PathBuf,
    daemons: Vec<(&'static str, Child)>,
}

fn find(program: &str) -> Option<PathBuf> {
    let path = std::env::var("PATH").unwrap_or_default() + ":/usr/sbin:/sbin";
    path.split(':')
        .map(|d| Path::new(d).join(program))
        .find(|p| p.is_file())
}

fn free_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port()
}

fn wait_for(what: &str, limit: Duration, mut done: impl FnMut() -> bool) -> Result<(), String> {
    let start = Instant::now();
    while !done() {
        if start.elapsed() > limit {
            return Err(format!("{what} did not happen within {limit:?}"));
        }
        std::thread::sleep(Duration::from_millis(200));
    }
    Ok(())
}

impl Cluster {
    /// Starts munged, slurmctld and slurmd, or says why it cannot.
    fn start() -> Result<Cluster, String> {
        for program in [
            "munged",
            "slurmctld",
            "slurmd",
            "sbatch",
            "squeue",
            "scancel",
            "sinfo",
        ] {
            find(program).ok_or_else(|| {
                format!("{program} is not installed (apt-get install slurm-wlm munge)")
            })?;
        }
        // SAFETY: geteuid has no preconditions.
        if unsafe { libc::geteuid() } != 0 {
            return Err("slurmd must run as root to start jobs".into());
        }
        let host = String::from_utf8(
            Command::new("hostname")
                .arg("-s")
                .output()
                .map_err(|e| format!("hostname: {e}"))?
                .stdout,
        )
        .unwrap()
        .trim()
        .to_string();
        let dir = tempfile::Builder::new()
            .prefix("vkshade-slurm-")
            .tempdir()
            .map_err(|e| e.to_string())?;
        let root = dir.path().to_path_buf();
        let d = root.as_path();
        use std::os::unix::fs::PermissionsExt;
        // munged's socket folder, and every folder above it, must be
        // enterable by everyone.
        std::fs::set_permissions(d, std::fs::Permissions::from_mode(0o755)).unwrap();
        for sub in ["state", "spool", "logs"] {
            std::fs::create_dir(d.join(sub)).unwrap();
        }
        let key = d.join("munge.key");
        let mut bytes = vec![0u8; 1024];
        std::io::Read::read_exact(
            &mut std::fs::File::open("/dev/urandom").unwrap(),
            &mut bytes,
        )
        .unwrap();
        std::fs::write(&key, &bytes).unwrap();
        std::fs::set_permissions(&key, std::fs::Permissions::from_mode(0o400)).unwrap();
        let socket = d.join("munge.sock");
        let (ctld_port, slurmd_port) = (free_port(), free_port());
        let conf = d.join("slurm.conf");
        let p = |name: &str| d.join(name).display().to_string();
        std::fs::write(
            &conf,
            format!(
                "ClusterName=vkshadetest\n\
                 SlurmctldHost={host}(127.0.0.1)\n\
                 SlurmUser=root\n\
                 SlurmctldPort={ctld_port}\n\
                 SlurmdPort={slurmd_port}\n\
                 AuthType=auth/munge\n\
                 CredType=cred/munge\n\
                 AuthInfo=socket={}\n\
                 StateSaveLocation={}\n\
                 SlurmdSpoolDir={}\n\
                 SlurmctldPidFile={}\n\
                 SlurmdPidFile={}\n\
                 SlurmctldLogFile={}\n\
                 SlurmdLogFile={}\n\
                 ProctrackType=proctrack/linuxproc\n\
                 TaskPlugin=task/none\n\
                 JobAcctGatherType=jobacct_gather/none\n\
                 AccountingStorageType=accounting_storage/none\n\
                 SchedulerType=sched/builtin\n\
                 SelectType=select/cons_tres\n\
                 SelectTypeParameters=CR_Core\n\
                 ReturnToService=2\n\
                 SlurmdParameters=config_overrides\n\
                 MpiDefault=none\n\
                 KillWait=5\n\
                 NodeName={host} NodeAddr=127.0.0.1 CPUs={} State=UNKNOWN\n\
                 PartitionName=test Nodes={host} Default=YES MaxTime=INFINITE State=UP\n",
                socket.display(),
                p("state"),
                p("spool"),
                p("slurmctld.pid"),
                p("slurmd.pid"),
                p("slurmctld.log"),
                p("slurmd.log"),
                std::thread::available_parallelism().map_or(1, |n| n.get()),
            ),
        )
        .unwrap();
        let mut cluster = Cluster {
            dir,
            conf,
            daemons: Vec::new(),
        };
        let log = |name: &str| std::fs::File::create(d.join(name)).unwrap();
        let spawn = |program: &str, args: &[String], out: std::fs::File| {
            Command::new(find(program).unwrap())
                .args(args)
                .env("SLURM_CONF", d.join("slurm.conf"))
                .stdin(Stdio::null())
                .stdout(out.try_clone().unwrap())
                .stderr(out)
                .spawn()
                .map_err(|e| format!("starting {program}: {e}"))
        };
        let munged = spawn(
            "munged",
            &[
                "--foreground".into(),
                "--force".into(),
                format!("--socket={}", socket.display()),
                format!("--key-file={}", key.display()),
                format!("--pid-file={}", p("munged.pid")),
                format!("--log-file={}", p("munged.log")),
                format!("--seed-file={}", p("munge.seed")),
            ],
            log("munged.out"),
        )?;
        cluster.daemons.push(("munged", munged));
        wait_for("munged's socket", Duration::from_secs(10), || {
            socket.exists()
        })
        .map_err(|e| cluster.explain(&e))?;
        let conf = cluster.conf.display().to_string();
        let ctld = spawn(
            "slurmctld",
            &["-D".into(), "-i".into(), "-f".into(), conf.clone()],
            log("slurmctld.out"),
        )?;
        cluster.daemons.push(("slurmctld", ctld));
        let slurmd = spawn(
            "slurmd",
            &["-D".into(), "-f".into(), conf, "-N".into(), host],
            log("slurmd.out"),
        )?;
        cluster.daemons.push(("slurmd", slurmd));
        let idle = || {
            cluster
                .run("sinfo", &["-h", "-o", "%T"])
                .is_ok_and(|s| s.trim() == "idle")
        };
        wait_for("the node to come up idle", Duration::from_secs(30), idle)
            .map_err(|e| cluster.explain(&e))?;
        Ok(cluster)
    }

    fn dir(&self) -> &Path {
        self.dir.path()
    }

    /// Why starting failed, with the daemons' own words.
    fn explain(&self, what: &str) -> String {
        let mut text = what.to_string();
        for name in ["munged.out", "slurmctld.out", "slurmd.out"] {
            if let Ok(log) = std::fs::read_to_string(self.dir().join(name)) {
                let tail: Vec<&str> = log.lines().rev().take(6).collect();
                text += &format!(
                    "\n{name}: {}",
                    tail.into_iter().rev().collect::<Vec<_>>().join("\n  ")
                );
            }
        }
        text
    }

    /// A Slurm client command against this cluster; its stdout.
    fn run(&self, program: &str, args: &[&str]) -> Result<String, String> {
        let o = Command::new(find(program).unwrap())
            .args(args)
            .env("SLURM_CONF", &self.conf)
            .output()
            .map_err(|e| e.to_string())?;
        if o.status.success() {
            Ok(String::from_utf8_lossy(&o.stdout).into_owned())
        } else {
            Err(format!(
                "{program} {args:?}: {}",
                String::from_utf8_lossy(&o.stderr)
            ))
        }
    }

    /// Submits the recipe as an array in `work`; the job ID.
    fn submit(&self, work: &Path, array: &str, export: &str) -> u64 {
        let script = common::repo().join("examples/slurm/frames.sbatch");
        let export = format!(
            "--export=ALL,VKSHADE={},MANIFEST=frames.json{export}",
            env!("CARGO_BIN_EXE_vkshade")
        );
        let out = self
            .run(
                "sbatch",
                &[
                    "--parsable",
                    &format!("--array={array}"),
                    &format!("--chdir={}", work.display()),
                    &export,
                    script.to_str().unwrap(),
                ],
            )
            .unwrap_or_else(|e| panic!("{}", self.explain(&e)));
        out.trim().split(';').next().unwrap().parse().unwrap()
    }

    fn running(&self, job: u64) -> bool {
        self.run("squeue", &["-h", "-j", &job.to_string(), "-o", "%i"])
            .is_ok_and(|s| !s.trim().is_empty())
    }

    fn wait(&self, job: u64) {
        wait_for(
            &format!("job {job} to end"),
            Duration::from_secs(240),
            || !self.running(job),
        )
        .unwrap_or_else(|e| panic!("{}", self.explain(&e)));
    }
}

impl Drop for Cluster {
    fn drop(&mut self) {
        // Jobs first, so that no slurmstepd outlives its slurmd.
        let _ = self.run("scancel", &["--full", "--partition=test"]);
        let _ = wait_for("the queue to empty", Duration::from_secs(15), || {
            self.run("squeue", &["-h", "-o", "%i"])
                .is_ok_and(|s| s.trim().is_empty())
        });
        for (_, child) in self.daemons.iter_mut().rev() {
            // SAFETY: kill(2) on our own child, not yet waited for.
            unsafe { libc::kill(child.id() as libc::pid_t, libc::SIGTERM) };
            let start = Instant::now();
            while child.try_wait().ok().flatten().is_none() {
                if start.elapsed() > Duration::from_secs(10) {
                    let _ = child.kill();
                    let _ = child.wait();
                    break;
                }
                std::thread::sleep(Duration::from_millis(50));
            }
        }
    }
}

/// A folder with a manifest of `frames` frames of `w`×`h` and `lights`
/// unculled lights each, their outputs in `out/`.
fn work(root: &Path, name: &str, frames: usize, (w, h): (u32, u32), lights: u32) -> PathBuf {
    let work = root.join(name);
    std::fs::create_dir_all(work.join("logs")).unwrap();
    let scene = format!(
        r#"{{"camera": {{"position": [0, 2.6, 7.8]}}, "materials": [{{}}],
            "light_sets": [{{"kind": "point", "count": {lights}, "seed": 3,
                "bounds": {{"min": [-5, 0.2, -5], "max": [5, 3, 5]}}, "luminance": [0.01, 0.05]}}],
            "gbuffer": {{"procedural": {{"preset": "demo", "width": {w}, "height": {h}}}}}}}"#
    );
    std::fs::write(work.join("scene.json"), scene).unwrap();
    let entries: Vec<serde_json::Value> = (0..frames)
        .map(|k| serde_json::json!({"scene": "scene.json", "output": format!("out/f{k}.exr")}))
        .collect();
    std::fs::write(
        work.join("frames.json"),
        serde_json::to_string(&entries).unwrap(),
    )
    .unwrap();
    work
}

/// What the tasks of `job` logged: per frame, how often it was rendered;
/// the shards of the summaries; and every log's text.
struct Logs {
    rendered: BTreeMap<u64, usize>,
    skipped: usize,
    shards: BTreeSet<String>,
    text: BTreeMap<String, String>,
}

fn logs(work: &Path, job: u64) -> Logs {
    let mut out = Logs {
        rendered: BTreeMap::new(),
        skipped: 0,
        shards: BTreeSet::new(),
        text: BTreeMap::new(),
    };
    for entry in std::fs::read_dir(work.join("logs")).unwrap() {
        let path = entry.unwrap().path();
        let name = path.file_name().unwrap().to_string_lossy().into_owned();
        if !name.starts_with(&format!("{job}_")) {
            continue;
        }
        let text = std::fs::read_to_string(&path).unwrap();
        for line in text.lines().filter(|l| l.starts_with('{')) {
            let v: serde_json::Value = serde_json::from_str(line).unwrap();
            if let Some(s) = v.get("summary") {
                out.shards.insert(s["shard"].as_str().unwrap().to_string());
            } else if v["status"] == "rendered" {
                *out.rendered
                    .entry(v["frame"].as_u64().unwrap())
                    .or_default() += 1;
            } else if v["status"] == "skipped" {
                out.skipped += 1;
            }
        }
        out.text.insert(name, text);
    }
    out
}

fn outputs(work: &Path) -> BTreeSet<String> {
    std::fs::read_dir(work.join("out"))
        .map(|d| {
            d.map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
                .collect()
        })
        .unwrap_or_default()
}

fn assert_complete(work: &Path, frames: usize, size: (u32, u32)) {
    let want: BTreeSet<String> = (0..frames).map(|k| format!("f{k}.exr")).collect();
    assert_eq!(
        outputs(work),
        want,
        "every frame's output, and nothing else"
    );
    for name in &want {
        let img = vkshade::ExrImage::read(&work.join("out").join(name), &Default::default())
            .expect("a valid EXR");
        assert_eq!((img.width, img.height), size, "{name}");
    }
}

fn shards(list: &[&str]) -> BTreeSet<String> {
    list.iter().map(|s| s.to_string()).collect()
}

#[test]
fn batch_arrays_on_a_real_slurm_cover_the_manifest_once() {
    let started = Instant::now();
    let cluster = match Cluster::start() {
        Ok(c) => c,
        Err(why) if std::env::var("CI").is_ok_and(|v| v == "true") => {
            panic!("Slurm could not be started, and CI=true: {why}")
        }
        Err(why) => {
            eprintln!("skipped: Slurm could not be started: {why}");
            return;
        }
    };
    let root = cluster.dir().join("work");
    let once = |l: &Logs, frames: u64| {
        assert_eq!(
            l.rendered.keys().copied().collect::<Vec<_>>(),
            (0..frames).collect::<Vec<_>>(),
            "{:?}",
            l.text
        );
        assert!(l.rendered.values().all(|&n| n == 1), "{:?}", l.rendered);
    };

    // The recipe with a 1-based range: shards 0/3, 1/3, 2/3.
    let a = work(&root, "range", 9, (48, 32), 8);
    let job = cluster.submit(&a, "1-3", "");
    cluster.wait(job);
    let first = logs(&a, job);
    once(&first, 9);
    assert_eq!(
        first.shards,
        shards(&["0/3", "1/3", "2/3"]),
        "{:?}",
        first.text
    );
    assert_complete(&a, 9, (48, 32));

    // Submitted again: every frame exists, nothing is rendered.
    let again = cluster.submit(&a, "1-3", "");
    cluster.wait(again);
    let second = logs(&a, again);
    assert!(second.rendered.is_empty(), "{:?}", second.text);
    assert_eq!(second.skipped, 9);

    // A stepped array (tasks 1, 3, 5) covers it too.
    let s = work(&root, "stepped", 9, (48, 32), 8);
    let job = cluster.submit(&s, "1-5:2", "");
    cluster.wait(job);
    let stepped = logs(&s, job);
    once(&stepped, 9);
    assert_eq!(stepped.shards, shards(&["0/3", "1/3", "2/3"]));
    assert_complete(&s, 9, (48, 32));

    // A list that is not a range fails every task before any frame.
    let l = work(&root, "list", 9, (48, 32), 8);
    let job = cluster.submit(&l, "0,1,5", "");
    cluster.wait(job);
    let listed = logs(&l, job);
    assert_eq!(listed.text.len(), 3, "three tasks");
    for (name, text) in &listed.text {
        assert!(text.contains("not a regular range"), "{name}: {text}");
    }
    assert!(listed.rendered.is_empty() && outputs(&l).is_empty());

    // A task cancelled mid-run says what it wrote; resubmitted alone with
    // the array's size, it renders only its missing frames.
    let c = work(&root, "cancel", 8, (640, 400), 3000);
    let job = cluster.submit(&c, "0-1", "");
    let task_log = c.join(format!("logs/{job}_1.out"));
    wait_for("task 1's first frame", Duration::from_secs(120), || {
        std::fs::read_to_string(&task_log).is_ok_and(|t| t.contains("\"status\":\"rendered\""))
    })
    .unwrap();
    cluster.run("scancel", &[&format!("{job}_1")]).unwrap();
    cluster.wait(job);
    let cancelled = logs(&c, job);
    let log = &cancelled.text[&format!("{job}_1.out")];
    let written = (1..=7)
        .step_by(2)
        .filter(|k| cancelled.rendered.contains_key(k))
        .count();
    assert!(
        (1..4).contains(&written),
        "task 1 was cancelled mid-run: {log}"
    );
    assert!(
        log.contains(&format!(
            "stopped by SIGTERM: {written} of this run's 4 frames were written"
        )),
        "{log}"
    );
    let rerun = cluster.submit(&c, "1", ",VKSHADE_SHARD_COUNT=2");
    cluster.wait(rerun);
    let resumed = logs(&c, rerun);
    assert_eq!(resumed.shards, shards(&["1/2"]), "{:?}", resumed.text);
    assert_eq!(resumed.skipped, written);
    let mut all = cancelled.rendered.clone();
    for (k, n) in &resumed.rendered {
        *all.entry(*k).or_default() += n;
    }
    assert_eq!(
        all.keys().copied().collect::<Vec<_>>(),
        (0..8).collect::<Vec<_>>()
    );
    assert!(all.values().all(|&n| n == 1), "no frame twice: {all:?}");
    assert_complete(&c, 8, (640, 400));
    eprintln!(
        "the Slurm test took {:.1} s",
        started.elapsed().as_secs_f64()
    );
}
