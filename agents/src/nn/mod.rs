//! Neural-network building blocks: MLPs, ensembles and the noise-prediction net (`nets`), the VP
//! schedule and reverse sampler (`diffusion`), AdamW and EMA (`optim`).

pub mod diffusion;
pub mod encoder;
pub mod nets;
pub mod optim;
