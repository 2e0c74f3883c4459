//! Times impala_small forward+backward at batch 256 on 64×64×9 frames (a probe for the visual
//! update benchmark: `cargo run --release --example enc_probe`).
use nspg_agents::nn::encoder::ImpalaEncoder;
use tch::{Device, Kind, Tensor, nn::VarStore};

fn main() {
    tch::set_num_threads(1);
    let vs = VarStore::new(Device::Cpu);
    let enc = ImpalaEncoder::small(&vs.root(), 64, 64, 9);
    let x = Tensor::randint(256, [256, 64, 64, 9], (Kind::Uint8, Device::Cpu));
    for mode in ["fwd", "fwd+bwd"] {
        let mut best = f64::INFINITY;
        for _ in 0..3 {
            let t0 = std::time::Instant::now();
            if mode == "fwd" {
                let _ = tch::no_grad(|| enc.forward(&x));
            } else {
                let y = enc.forward(&x).sum(Kind::Float);
                y.backward();
            }
            best = best.min(t0.elapsed().as_secs_f64() * 1e3);
        }
        println!("{mode}: {best:.1} ms");
    }
}
