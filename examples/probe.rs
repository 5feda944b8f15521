use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use hexnav::core::capability::CapabilityModel;
use hexnav::core::env::{terrain, Dynamics};
fn main() {
    let bytes = std::fs::read(std::env::args().nth(1).unwrap()).unwrap();
    let model = CapabilityModel::from_safetensors(&bytes).unwrap();
    let enc = model.encoding(0.25);
    let dynamics = Dynamics::terrain(0.25);
    let mut rng = ChaCha8Rng::seed_from_u64(99);
    let mut hist = [0usize; 8]; let mut tot = [0usize; 8];
    let edges = [0.001, 0.003, 0.01, 0.03, 0.1, 0.3, 1.0, f32::INFINITY];
    let mut input = vec![0.0; enc.input_len()];
    for _ in 0..100 {
        let t = terrain::generate(28, terrain::TerrainOptions::default(), &mut rng);
        let map = &t.heights;
        for i in 0..map.len() {
            let c = map.cell(i);
            if !map[c].is_finite() { continue; }
            enc.encode(map, c, &mut input);
            let p = model.probabilities(&input, 1);
            for a in 0..8 {
                let row = &p[a*9..a*9+9];
                let pred = row.iter().enumerate().fold((0, f32::MIN), |b, (k, &v)| if v > b.1 { (k, v) } else { b }).0;
                let to = dynamics.step(map, c, a);
                let truth = ((to.row as i64 - c.row as i64 + 1) * 3 + (to.col as i64 - c.col as i64 + 1)) as usize;
                let m = dynamics.margin(map, c, a).unwrap_or(f32::INFINITY);
                let b = edges.iter().position(|&e| m <= e).unwrap();
                tot[b] += 1; if pred != truth { hist[b] += 1; if b >= 6 && hist[b] <= 6 { println!("a={a} pred={pred} truth={truth} m={m:.2} x={:?} mask={:?} p={:?}", &input[..9].iter().map(|v| (v*100.0).round()/100.0).collect::<Vec<_>>(), &input[9..], row.iter().map(|v| (v*100.0).round()/100.0).collect::<Vec<_>>()); } }
            }
        }
    }
    for b in 0..8 { println!("margin<={:>8}: {:>7} pairs, {:>6} wrong ({:.4}%)", edges[b], tot[b], hist[b], 100.0*hist[b] as f64/tot[b].max(1) as f64); }
}
