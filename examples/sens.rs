use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use hexnav::core::env::{terrain, Dynamics};
use hexnav::core::kernels::Kernels;
use hexnav::core::metrics::{score_policy, Score};
use hexnav::core::value_iteration::{value_iteration, ViOptions};
use hexnav::core::dijkstra;
fn main() {
    for m in [28usize, 45, 100] {
    for delta in [-1e-2f32, -1e-3, 1e-4, 1e-3, 1e-2] {
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let mut score = Score::default();
        let n = if m == 100 { 30 } else { 100 };
        for _ in 0..n {
            let t = terrain::generate(m, terrain::TerrainOptions::default(), &mut rng);
            let truth = Dynamics::terrain(0.25);
            let model = Dynamics::terrain(0.25 * (1.0 + delta));
            let k = Kernels::from_dynamics(&t.heights, &model);
            let vm = value_iteration(&k, t.goal, ViOptions::default(), None);
            let dist = dijkstra::distances(&t.heights, &truth, t.goal);
            score.add(score_policy(&t.heights, &truth, t.goal, &vm.policy, &dist));
        }
        println!("m={m} delta={delta:+e}: opt {:.2} suc {:.2}", score.pct_opt(), score.pct_suc());
    }}
}
