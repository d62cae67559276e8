use qpgen::math::simulate::{AnyMirror, Status};
use qpgen::math::solver_data::solver_data;
use qpgen::{Method, Scalar};
use std::path::Path;
fn main() {
    let path = std::env::args().nth(1).unwrap_or("polytopes/hull28.json".into());
    let scalar = if std::env::args().nth(2).as_deref() == Some("f32") { Scalar::F32 } else { Scalar::F64 };
    let file = qpgen::read(Path::new(&path)).unwrap();
    let poly = qpgen::validate(&file, Path::new(&path)).unwrap();
    let d = solver_data(&poly, scalar, Some(60)).unwrap();
    let exact = AnyMirror::new(&solver_data(&poly, Scalar::F64, None).unwrap());
    let mirror = AnyMirror::new(&d);
    let t = std::time::Instant::now();
    let wc = qpgen::math::worst_case::search(&d, Method::InteriorPoint, 100_000, 2);
    println!("{:?} in {:?}", wc.lines(), t.elapsed());
    let t = std::time::Instant::now();
    let wc = qpgen::math::worst_case::search(&d, Method::ActiveSet, 100_000, 2);
    println!("{:?} in {:?}", wc.lines(), t.elapsed());
    // accuracy: random points
    let mut seed = 1u64;
    let mut rnd = || { seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407); ((seed >> 11) as f64) / (1u64<<53) as f64 };
    let mut worst = 0.0f64; let mut hist = vec![0usize; 70]; let mut bad = 0;
    for _ in 0..20000 {
        let k = rnd();
        let r = 10f64.powf(-8.0 + 10.0 * rnd());
        let y: Vec<f64> = d.center.iter().map(|c| c + d.scale * (1.0 + r) * (2.0*rnd()-1.0) * if k < 0.5 {1.0} else {3.0}).collect();
        let a = exact.run(Method::ActiveSet, &y).unwrap();
        let b = mirror.run(Method::InteriorPoint, &y).unwrap();
        if b.status != Status::Solved && b.status != Status::Inside { bad += 1; }
        hist[b.iterations as usize] += 1;
        let mag = d.scale + y.iter().zip(&d.center).map(|(a,b)| (a-b).abs()).fold(0.0,f64::max);
        let e = a.x.iter().zip(&b.x).map(|(p,q)| (p-q).abs()).fold(0.0,f64::max) / mag;
        if e > worst { worst = e; println!("worst {e:e} at {y:?} {:?} iters {}", b.status, b.iterations); }
    }
    println!("worst rel {worst:e} bad {bad} hist {:?}", hist.iter().enumerate().filter(|(_, c)| **c > 0).collect::<Vec<_>>());
}
