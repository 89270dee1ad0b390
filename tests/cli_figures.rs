//! `trmeta figures`: the SVGs rendered from a results directory's `figures.csv` alone are
//! byte-identical to those the run wrote (with replicates: the pooled meta curve too), and a
//! damaged `figures.csv` is a clear error.

mod cli_common;

use std::fs;

use cli_common::*;

#[test]
fn figures_from_the_table_alone_equal_the_runs_figures() {
    let dir = tempfile::tempdir().expect("tempdir");
    for (name, profile) in [("elikoeidis", "ci"), ("minigolf", "ci")] {
        let s = spec(name);
        ok_in(dir.path(), &["run", &s, "--profile", profile, "--quiet"]);
        let results = dir.path().join("results").join(name).join(profile);
        let out = dir.path().join(format!("re-{name}"));
        let o = ok_in(
            dir.path(),
            &[
                "figures",
                &results.to_string_lossy(),
                "--out",
                &out.to_string_lossy(),
            ],
        );
        let mut n = 0;
        for e in fs::read_dir(results.join("figures")).expect("figures/") {
            let path = e.expect("entry").path();
            let again = out.join(path.file_name().expect("name"));
            assert!(
                fs::read(&path).expect("svg") == fs::read(&again).expect("re-rendered svg"),
                "{} differs when rendered from figures.csv",
                path.display()
            );
            n += 1;
        }
        assert!(n >= 2, "{name}: {n} figures");
        assert!(
            stderr(&o).contains(&format!("wrote {n} figures")),
            "{}",
            stderr(&o)
        );
    }
}

#[test]
fn a_damaged_figures_table_is_an_error_not_a_panic() {
    let dir = tempfile::tempdir().expect("tempdir");
    for (text, says) in [
        ("", "empty"),
        ("figure,title\n", "expected the columns"),
        (
            "figure,title,x_label,y_label,log_y,series,colour,x,y,lo,hi\nf,t,x,y,maybe,s,0,0,1,0,2\n",
            "log_y",
        ),
        (
            "figure,title,x_label,y_label,log_y,series,colour,x,y,lo,hi\nf,t,x,y,false,s,0,zero,1,0,2\n",
            "not a number",
        ),
    ] {
        fs::write(dir.path().join("figures.csv"), text).expect("write");
        let o = run_in(dir.path(), &["figures", "."]);
        assert_eq!(o.status.code(), Some(1), "{text:?}: {}", stderr(&o));
        assert!(stderr(&o).contains(says), "{text:?}: {}", stderr(&o));
    }
    let o = run_in(dir.path(), &["figures", "missing-dir"]);
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("cannot read"), "{}", stderr(&o));
}
