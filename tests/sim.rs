#![cfg(not(target_arch = "wasm32"))]
//! `mfrbp simulate`'s library: the generated network and demand run in SUMO (when it is
//! installed; `pip install eclipse-sumo`), the FCD -> NGSIM writer round-trips through the
//! project's reader, lanes and the road-following frame convert as hand-checked, a missing
//! SUMO says how to install it, and the realism figures match hand-computed ones.

use std::ffi::OsString;
use std::path::{Path, PathBuf};

use mfrbp::ngsim::{prepare, read_recordings, ReadOptions, Recording};
use mfrbp::sim::demand::{Class, Demand, VehicleType, I80_HOV_SHARE};
use mfrbp::sim::fcd::{FcdReader, Step};
use mfrbp::sim::network::{local_ft, LANE_WIDTH_M, M_PER_FT};
use mfrbp::sim::ngsim_writer::NgsimWriter;
use mfrbp::sim::{realism, simulate, Search, SimOptions, Site, Sumo};
use mfrbp::units::CSV_HEADER;

/// SUMO as `simulate` finds it, or None (and a note) where it is not installed.
fn sumo_or_skip(test: &str) -> Option<Sumo> {
    match Sumo::find(&Search::from_env()) {
        Ok(s) => Some(s),
        Err(e) => {
            eprintln!("{test}: skipped, {e}");
            None
        }
    }
}

fn read_back(path: &Path) -> Vec<Recording> {
    let bytes = std::fs::read(path).unwrap();
    let name = path.file_name().unwrap().to_string_lossy().into_owned();
    read_recordings(&bytes[..], &name, &ReadOptions::default()).unwrap().0
}

fn temp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("mfrbp-test-sim-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

// ---------------------------------------------------------------------------------------
// SUMO runs (skipped without SUMO)
// ---------------------------------------------------------------------------------------

/// 20 simulated seconds of each site after a 40 s warm-up: SUMO accepts the generated
/// network and routes, the file reads and prepares, the lanes are the site's, and the same
/// seed gives the same bytes.
#[test]
fn short_runs_of_both_sites_are_valid_ngsim() {
    let Some(_) = sumo_or_skip("short_runs_of_both_sites_are_valid_ngsim") else { return };
    let dir = temp_dir("short");
    for (site, lanes) in [(Site::Us101, 1..=8u8), (Site::I80, 1..=7u8)] {
        let out = dir.join(format!("{}-simulated.csv", site.name()));
        let work = dir.join(format!("{}-sumo", site.name()));
        let mut opts = SimOptions::new(site, 20.0 / 60.0, 7, &out);
        opts.warmup_s = 40.0;
        opts.work_dir = Some(work.clone());
        let report = simulate(&opts, &|_| {}).unwrap();
        assert!(report.vehicles > 20, "{site:?}: {} vehicles", report.vehicles);
        assert_eq!(report.simulated_s, 20.0, "{site:?}: frames 1..=200");

        // The connections are same-slot lanes only: nothing across a gore.
        let net = std::fs::read_to_string(work.join("road.net.xml")).unwrap();
        assert!(!net.contains(r#"<connection from="approach" to="onramp""#), "{site:?}: main road joined to the ramp");
        assert!(!net.contains(r#"<connection from="ramp_approach" to="main_up""#), "{site:?}: ramp joined to the main road");

        let text = std::fs::read_to_string(&out).unwrap();
        assert_eq!(text.lines().next(), Some(CSV_HEADER));
        assert_eq!(text.lines().count() as u64, report.rows + 1);
        let recs = read_back(&out);
        assert_eq!(recs.len(), 1, "{site:?}: one recording");
        let rec = &recs[0];
        assert_eq!(rec.location, site.location());
        assert_eq!(rec.vehicles, report.vehicles);
        assert_eq!(rec.rows, report.rows);
        assert_eq!(rec.frame_range(), Some((1, 200)));
        let study_ft = site.road().study_m / M_PER_FT;
        for t in &rec.tracks {
            assert!(t.y.iter().all(|&y| (0.0..=study_ft as f32 + 0.01).contains(&y)), "{site:?}: Local_Y outside the study area");
            assert!(t.x.iter().all(|&x| (0.0..=8.0 * 12.0).contains(&x)), "{site:?}: Local_X off the road");
            assert!(t.lane.iter().all(|l| lanes.contains(l)), "{site:?}: lanes {:?}", t.lane);
            assert!([1, 2, 3].contains(&t.class) && t.length > 5.0 && t.width > 1.5, "{site:?}: a vehicle of class {} {} x {} ft", t.class, t.length, t.width);
            // Front bumpers move forward at no more than 100 mph.
            assert!(t.y.windows(2).all(|w| (-0.01..=14.7).contains(&(w[1] - w[0]))), "{site:?}: vehicle {} jumps", t.vehicle_id);
        }
        let prepared = prepare(rec.clone());
        assert!(!prepared.samples.is_empty(), "{site:?}: 20 s with 3 s histories give samples");

        // Seeded: a second run gives the same file.
        let again = dir.join(format!("{}-simulated-again.csv", site.name()));
        let mut opts2 = SimOptions::new(site, 20.0 / 60.0, 7, &again);
        opts2.warmup_s = 40.0;
        simulate(&opts2, &|_| {}).unwrap();
        assert!(std::fs::read(&again).unwrap() == text.as_bytes(), "{site:?}: the same seed gave another file");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

/// A `.gz` name gives a gzip file that the reader takes as it is.
#[test]
fn gz_output_is_gzip() {
    let Some(_) = sumo_or_skip("gz_output_is_gzip") else { return };
    let dir = temp_dir("gz");
    let out = dir.join("us101-simulated.csv.gz");
    let mut opts = SimOptions::new(Site::Us101, 0.1, 3, &out);
    opts.warmup_s = 30.0;
    let report = simulate(&opts, &|_| {}).unwrap();
    let bytes = std::fs::read(&out).unwrap();
    assert_eq!(&bytes[..2], &[0x1f, 0x8b]);
    assert_eq!(report.bytes, bytes.len() as u64);
    assert_eq!(read_back(&out)[0].rows, report.rows);
    assert!(!dir.join("us101-simulated.csv.partial").exists());
    std::fs::remove_dir_all(&dir).unwrap();
}

// ---------------------------------------------------------------------------------------
// FCD -> NGSIM CSV
// ---------------------------------------------------------------------------------------

fn types() -> Vec<VehicleType> {
    vec![
        VehicleType { id: "car".into(), class: Class::Auto, length_m: 4.572, width_m: 1.8288, hov: false, tau_s: 1.4, probability: 0.9 },
        VehicleType { id: "lorry".into(), class: Class::Truck, length_m: 12.192, width_m: 2.4384, hov: false, tau_s: 1.7, probability: 0.1 },
    ]
}

/// Two steps of US-101: vehicle "a" (a car) in lane 3 behind "b" (a truck), "c" on the
/// approach (not written), "d" at the end of the on-ramp. x is Local_Y, -y Local_X, metres.
/// The configuration comment holds a '>' and the id an entity, as the parser must allow.
const FCD: &str = r#"<?xml version="1.0" encoding="UTF-8"?>
<!-- generated by sumo: <configuration> a > b </configuration> -->
<fcd-export xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance">
    <timestep time="9.90">
        <vehicle id="a" x="30.480" y="-9.144" type="car" speed="10.000" lane="main_up_2" acceleration="0.500" accelerationLat="0.000"/>
    </timestep>
    <timestep time="10.00">
        <vehicle id="a" x="30.480" y="-9.144" type="car" speed="10.000" lane="main_up_2" acceleration="0.500" accelerationLat="0.000"/>
        <vehicle id="b&amp;1" x="60.960" y="-9.144" type="lorry" speed="12.192" lane="main_up_2" acceleration="-0.3048" accelerationLat="0.000"/>
        <vehicle id="c" x="-5.000" y="-1.829" type="car" speed="20.000" lane="approach_4" acceleration="0.000" accelerationLat="0.000"/>
        <vehicle id="d" x="150.000" y="-20.1168" type="car" speed="0.000" lane="onramp_0" acceleration="0.000" accelerationLat="0.000"/>
    </timestep>
    <timestep time="10.10">
        <vehicle id="b&amp;1" x="62.179" y="-9.144" type="lorry" speed="12.192" lane="main_up_2" acceleration="0.000" accelerationLat="0.000"/>
        <vehicle id="a" x="31.480" y="-10.9728" type="car" speed="10.000" lane="main_up_1" acceleration="0.000" accelerationLat="0.000"/>
    </timestep>
</fcd-export>
"#;

fn convert(fcd: &str, first_s: f64) -> (String, NgsimWriter<'static>) {
    let road: &'static _ = Box::leak(Box::new(Site::Us101.road()));
    let types: &'static _ = Box::leak(Box::new(types()));
    let mut writer = NgsimWriter::new(road, types, first_s);
    let mut reader = FcdReader::new(fcd.as_bytes(), "test.fcd.xml");
    while let Some(step) = reader.next_step().unwrap() {
        writer.push(&step).unwrap();
    }
    let mut csv = Vec::new();
    writer.write_csv(&mut csv).unwrap();
    (String::from_utf8(csv).unwrap(), writer)
}

#[test]
fn fcd_round_trips_through_the_reader() {
    // Frame 1 at 10.0 s: the 9.9 s step is warm-up.
    let (csv, writer) = convert(FCD, 10.0);
    assert_eq!((writer.vehicles(), writer.rows(), writer.frames()), (3, 5, 2));
    let (recs, report) = read_recordings(csv.as_bytes(), "us101-simulated.csv", &ReadOptions::default()).unwrap();
    assert_eq!(report.rows, 5);
    let rec = &recs[0];
    assert_eq!(rec.location, "us-101");
    // Ids in order of appearance: a = 1, b = 2, d = 3 (c is outside the study area).
    let ids: Vec<u32> = rec.tracks.iter().map(|t| t.vehicle_id).collect();
    assert_eq!(ids, [1, 2, 3]);
    let a = &rec.tracks[0];
    assert_eq!(a.first_frame, 1);
    // x 30.48 m = 100 ft along; y -9.144 m = 30 ft from the median edge: lane 3 (24-36 ft).
    assert_eq!(a.y, [100.0, 103.281]); // 31.48 m / 0.3048 = 103.2808 ft
    assert_eq!(a.x, [30.0, 36.0]);
    assert_eq!(a.lane, [3, 4]); // SUMO main_up_2 then main_up_1: NGSIM lanes 3, then 4
    assert_eq!((a.length, a.width, a.class), (15.0, 6.0, 2));
    let b = &rec.tracks[1];
    assert_eq!((b.first_frame, b.len(), b.length, b.width, b.class), (1, 2, 40.0, 8.0, 3));
    let d = &rec.tracks[2];
    // The on-ramp, 150 m = 492.126 ft along; the reader merges US-101's lane 7 into 6.
    assert_eq!((d.lane[0], d.x[0], d.y[0]), (6, 66.0, 492.126));
    assert!(!prepare(rec.clone()).recording.tracks.is_empty());

    // The columns the reader does not keep, frame 1: a follows b (lane 3) by 100 ft, at
    // 32.81 ft/s: 3.05 s; b has no leader, a behind it; d stands still alone in lane 7.
    let rows: Vec<Vec<&str>> = csv.lines().skip(1).map(|l| l.split(',').collect()).collect();
    assert!(rows.iter().all(|r| r.len() == 25));
    let col = |name: &str| CSV_HEADER.split(',').position(|c| c == name).unwrap();
    let pick = |r: &Vec<&str>, names: &[&str]| names.iter().map(|n| r[col(n)].to_string()).collect::<Vec<_>>().join(" ");
    let cols = [
        "Vehicle_ID",
        "Frame_ID",
        "Total_Frames",
        "Global_Time",
        "v_Vel",
        "v_Acc",
        "Lane_ID",
        "Preceding",
        "Following",
        "Space_Headway",
        "Time_Headway",
        "Location",
    ];
    assert_eq!(pick(&rows[0], &cols), "1 1 2 1118847000100 32.81 1.64 3 2 0 100.00 3.05 us-101");
    assert_eq!(pick(&rows[1], &cols), "1 2 2 1118847000200 32.81 0.00 4 0 0 0.00 0.00 us-101"); // alone in lane 4
    assert_eq!(pick(&rows[2], &cols), "2 1 2 1118847000100 40.00 -1.00 3 0 1 0.00 0.00 us-101");
    assert_eq!(pick(&rows[4], &cols), "3 1 1 1118847000100 0.00 0.00 7 0 0 0.00 0.00 us-101");
}

#[test]
fn fcd_errors_say_where_and_what() {
    let road = Site::Us101.road();
    let types = types();
    let err = |fcd: &str| -> String {
        let mut writer = NgsimWriter::new(&road, &types, 0.0);
        let mut reader = FcdReader::new(fcd.as_bytes(), "bad.xml");
        loop {
            match reader.next_step() {
                Ok(Some(step)) => {
                    if let Err(e) = writer.push(&step) {
                        return e.to_string();
                    }
                }
                Ok(None) => panic!("no error in {fcd:?}"),
                Err(e) => return e.to_string(),
            }
        }
    };
    let v = |attrs: &str| format!("<fcd-export>\n<timestep time=\"0.00\">\n<vehicle {attrs}/>\n</timestep>\n</fcd-export>\n");
    let full = r#"id="a" x="1" y="-1" speed="1" lane="main_up_0" type="car""#;
    assert!(err(&v(full)).contains("bad.xml:3: no acceleration attribute (run sumo with --fcd-output.acceleration)"), "{}", err(&v(full)));
    let e = err(&v(&full.replace("x=\"1\"", "x=\"one\"").replace("car\"", "car\" acceleration=\"0\"")));
    assert!(e.contains("bad.xml:3: x is not a finite number, found \"one\""), "{e}");
    let e = err(&v(&full.replace("main_up_0", "main_up_7").replace("car\"", "car\" acceleration=\"0\"")));
    assert!(e.contains("lane \"main_up_7\" is not a lane of the generated us101 road"), "{e}");
    let e = err(&v(&full.replace("car\"", "bus\" acceleration=\"0\"")));
    assert!(e.contains("type \"bus\" is not one of the generated types"), "{e}");
    let e = err("<fcd-export>\n<timestep time=\"0.00\">\n<vehicle id=\"a\"");
    assert!(e.contains("bad.xml:3: the file ends inside a tag"), "{e}");
    let e = err("<fcd-export>\n<timestep time=\"0.00\">\n");
    assert!(e.contains("the file ends inside a <timestep>"), "{e}");
    let steps = "<timestep time=\"0.00\"/>\n<timestep time=\"0.04\"/>\n";
    assert!(err(steps).contains("SUMO must run with --step-length 0.1"), "{}", err(steps));
}

#[test]
fn fcd_reader_reads_steps_in_order() {
    let mut r = FcdReader::new(FCD.as_bytes(), "t");
    let mut steps: Vec<Step> = Vec::new();
    while let Some(s) = r.next_step().unwrap() {
        steps.push(s);
    }
    assert_eq!(steps.iter().map(|s| s.time).collect::<Vec<_>>(), [9.9, 10.0, 10.1]);
    assert_eq!(steps[1].vehicles.len(), 4);
    let b = &steps[1].vehicles[1];
    assert_eq!((b.id.as_str(), b.x, b.lane.as_str(), b.vehicle_type.as_str(), b.acceleration), ("b&1", 60.96, "main_up_2", "lorry", -0.3048));
}

// ---------------------------------------------------------------------------------------
// Lanes and the road-following frame
// ---------------------------------------------------------------------------------------

#[test]
fn sumo_lanes_become_ngsim_lanes() {
    let us = Site::Us101.road();
    // SUMO numbers from the right (0), NGSIM from the median (1).
    for (sumo, ngsim) in [
        ("main_up_0", 5),
        ("main_up_4", 1),
        ("approach_0", 5),
        ("weave_0", 6),
        ("weave_1", 5),
        ("weave_5", 1),
        ("onramp_0", 7),
        ("offramp_0", 8),
        ("main_down_0", 5),
    ] {
        assert_eq!(us.ngsim_lane(sumo).unwrap(), ngsim, "{sumo}");
    }
    let i80 = Site::I80.road();
    for (sumo, ngsim) in [("main_up_0", 6), ("main_up_5", 1), ("merge_0", 7), ("merge_1", 6), ("merge_6", 1), ("onramp_0", 7)] {
        assert_eq!(i80.ngsim_lane(sumo).unwrap(), ngsim, "i80 {sumo}");
    }
    for bad in ["main_up_5", "nowhere_0", "main_up", ":n1_0_0"] {
        assert!(us.ngsim_lane(bad).unwrap_err().to_string().contains(&format!("lane {bad:?} is not a lane")), "{bad}");
    }
}

#[test]
fn positions_convert_to_the_road_following_frame() {
    // SUMO lane 0 of a 5-lane edge: its centre is 4.5 lanes right of the median edge,
    // y = -4.5 * 12 ft = -54 ft, which is NGSIM lane 5 (48-60 ft) at Local_X 54 ft.
    let y = -4.5 * LANE_WIDTH_M;
    let (x_ft, y_ft) = local_ft(100.0, y);
    assert!((x_ft - 54.0).abs() < 1e-9 && (y_ft - 328.083_989_5).abs() < 1e-6, "{x_ft} {y_ft}");
    // The generated edges lie so: the 5-lane main edge on the median line, the on-ramp
    // (slot 6) with its left border 5 lanes (60 ft = 18.288 m) right of it.
    let edges = Site::Us101.road().edges_xml();
    let main = edges.lines().find(|l| l.contains(r#"id="main_up""#)).unwrap();
    assert!(main.contains(r#"numLanes="5""#) && main.contains(r#"width="3.6576""#) && !main.contains("shape"), "{main}");
    let ramp = edges.lines().find(|l| l.contains(r#"id="onramp""#)).unwrap();
    assert!(ramp.contains(r#"shape="0.00,-18.29 189.20,-18.29""#), "{ramp}");
    // I-80's HOV lane is the median lane: index 5 of a 6-lane edge.
    let i80 = Site::I80.road().edges_xml();
    assert!(i80.contains(r#"<lane index="5" allow="hov motorcycle"/>"#), "{i80}");
}

#[test]
fn connections_join_lanes_of_the_same_slot() {
    let con = Site::Us101.road().connections_xml();
    // main_up lane 0 (NGSIM 5) -> weave lane 1 (NGSIM 5); the on-ramp -> the auxiliary lane.
    assert!(con.contains(r#"<connection from="main_up" to="weave" fromLane="0" toLane="1"/>"#));
    assert!(con.contains(r#"<connection from="onramp" to="weave" fromLane="0" toLane="0"/>"#));
    assert!(con.contains(r#"<connection from="weave" to="offramp" fromLane="0" toLane="0"/>"#));
    assert!(!con.contains(r#"from="approach" to="onramp""#));
    // I-80's acceleration lane (merge lane 0, slot 7) ends: no connection leaves it.
    let i80 = Site::I80.road().connections_xml();
    assert!(!i80.contains(r#"from="merge" to="main_down" fromLane="0""#));
    assert!(i80.contains(r#"<connection from="merge" to="main_down" fromLane="1" toLane="0"/>"#));
}

#[test]
fn demand_draws_sizes_per_seed() {
    let a = Demand::of(Site::Us101, 1);
    assert_eq!(a, Demand::of(Site::Us101, 1));
    assert_ne!(a.types, Demand::of(Site::Us101, 2).types);
    let total: f64 = a.types.iter().map(|t| t.probability).sum();
    assert!((total - 1.0).abs() < 1e-9, "{total}");
    let trucks: f64 = a.types.iter().filter(|t| t.class == Class::Truck).map(|t| t.probability).sum();
    assert!((trucks - 0.038).abs() < 1e-9);
    let i80 = Demand::of(Site::I80, 1);
    let hov: f64 = i80.types.iter().filter(|t| t.hov).map(|t| t.probability).sum();
    assert!((hov - I80_HOV_SHARE * (1.0 - 0.038 - 0.005)).abs() < 1e-9, "{hov}");
    let xml = a.routes_xml(60.0);
    assert!(xml.contains(r#"<flow id="through" route="through" type="fleet" begin="0" end="60.0""#), "{xml}");
}

// ---------------------------------------------------------------------------------------
// Missing SUMO
// ---------------------------------------------------------------------------------------

#[test]
fn missing_sumo_says_how_to_install_it() {
    let search = Search { path: Some(OsString::new()), sumo_home: Some("/nonexistent/sumo".into()) };
    let e = Sumo::find(&search).unwrap_err().to_string();
    assert!(e.contains("pip install eclipse-sumo"), "{e}");
    assert!(e.contains("SUMO_HOME=/nonexistent/sumo (no bin/sumo and bin/netconvert there)"), "{e}");
    assert!(e.starts_with("SUMO not found"), "{e}");
}

// ---------------------------------------------------------------------------------------
// Realism figures
// ---------------------------------------------------------------------------------------

/// A vehicle at constant speed for [`csv_of`].
struct Driver {
    id: u32,
    lane: u8,
    /// Local_Y at frame 1, ft; speed, ft/s.
    y0: f32,
    v: f32,
    /// (frame, lane): the lane from that frame on.
    change: Option<(u32, u8)>,
}

/// An NGSIM CSV of `drivers` over frames 1..=frames, each in its lane's centre.
fn csv_of(drivers: &[Driver], frames: u32) -> String {
    let mut s = format!("{CSV_HEADER}\n");
    for &Driver { id, lane, y0, v, change } in drivers {
        for f in 1..=frames {
            let l = match change {
                Some((k, to)) if f >= k => to,
                _ => lane,
            };
            let y = y0 + v * 0.1 * (f - 1) as f32;
            s += &format!("{id},{f},{frames},{},{},{y},0,0,15,6,2,{v},0,{l},,,,,,,0,0,0,0,us-101\n", 1_118_847_000_000 + 100 * f as i64, 12.0 * l as f32 - 6.0);
        }
    }
    s
}

#[test]
fn figures_match_hand_computed_ones() {
    // Lane 2: three vehicles 100 ft apart at 50 ft/s (15.24 m/s). Lane 1: one at 30 ft/s,
    // far ahead, that changes to lane 2 at frame 51. 101 frames = 10 s.
    let drivers = [
        Driver { id: 1, lane: 2, y0: 0.0, v: 50.0, change: None },
        Driver { id: 2, lane: 2, y0: 100.0, v: 50.0, change: None },
        Driver { id: 3, lane: 2, y0: 200.0, v: 50.0, change: None },
        Driver { id: 4, lane: 1, y0: 1000.0, v: 30.0, change: Some((51, 2)) },
    ];
    let text = csv_of(&drivers, 101);
    let (recs, _) = read_recordings(text.as_bytes(), "t.csv", &ReadOptions::default()).unwrap();
    let f = realism::figures(&recs);
    assert_eq!(f.vehicles, 4);
    // 3 vehicles * 100 steps * 5 ft + 100 steps * 3 ft = 1800 ft = 0.54864 km.
    assert!((f.vehicle_km - 0.548_64).abs() < 1e-6, "{}", f.vehicle_km);
    let lane = |l: u8| f.lane_speed_mps.iter().find(|&&(k, _)| k == l).unwrap().1;
    // Lane 1: 50 steps of 3 ft; lane 2: 300 steps of 5 ft and 50 of 3 ft.
    assert!((lane(1) - 30.0 * M_PER_FT).abs() < 1e-4);
    assert!((lane(2) - (1500.0 + 150.0) / (350.0 * 0.1) * M_PER_FT).abs() < 1e-4, "{}", lane(2));
    // Lane changes: 1 over 0.54864 km.
    assert!((f.lane_changes_per_veh_km - 1.0 / 0.548_64).abs() < 1e-6);
    // Pairs: 1 -> 2 and 2 -> 3 in each of 101 frames, 100 ft at 50 ft/s: 2 s. From frame 51
    // (k = 50..=100 steps in) vehicle 3 follows 4 by 800 - 2k ft: 51 pairs, 33,150 ft, at
    // least 12 s. The median is 2 s, the mean larger; density = 253 pairs over
    // 202 * 100 + 33,150 = 53,350 ft.
    assert!((f.headway_median_s - 2.0).abs() < 1e-3, "{}", f.headway_median_s);
    assert!(f.headway_mean_s > 3.0, "{}", f.headway_mean_s);
    let density = 1000.0 * 253.0 / (53_350.0 * M_PER_FT);
    assert!((f.density_veh_per_km_lane - density).abs() < 1e-3, "{} vs {density}", f.density_veh_per_km_lane);
    let table = realism::table(&[("real", &f), ("simulated", &f)]);
    assert!(table.contains("lane 2 speed (m/s)") && table.contains("time headway median (s)") && table.contains("real  simulated"), "{table}");
}

/// Prints the realism tables of 3-minute runs against the real files in `NGSIM_DIR` (else
/// ../shared/ngsim): US-101 against the dense 07:50 file, I-80 against the 16:00 pairs file
/// (its speeds; its headways and density span unrecorded vehicles). Run with
/// `cargo test --release --test sim -- --ignored --nocapture`.
#[test]
#[ignore]
fn realism_tables() {
    let Some(_) = sumo_or_skip("realism_tables") else { return };
    let data = std::env::var_os("NGSIM_DIR").map(PathBuf::from).unwrap_or_else(|| PathBuf::from("../shared/ngsim"));
    for (site, file) in [(Site::Us101, "us101-0750-0805-commonroad.csv.gz"), (Site::I80, "i80-1600-1615-pairs-sparse.csv.gz")] {
        let out = std::env::temp_dir().join(mfrbp::sim::default_file_name(site, 3.0, 1));
        let report = simulate(&SimOptions::new(site, 3.0, 1, &out), &|m| eprintln!("{m}")).unwrap();
        let real = realism::figures(&realism::load(&data.join(file), Some(site.location())).unwrap());
        println!("{} ({file} vs {}):", site.name(), out.display());
        println!("{}", realism::table(&[("real", &real), ("simulated", &report.figures)]));
        println!("{} vehicles, {} rows, {} bytes, {:.1} s wall ({:.1} s in sumo)\n", report.vehicles, report.rows, report.bytes, report.wall_s, report.sumo_s);
        std::fs::remove_file(&out).unwrap();
    }
}
