//! OGBench manipulation (cube-single, cube-double, puzzle-3x3, puzzle-4x4): the scenes so far
//! ([`scene`]); the envs, tasks and controller come next (see the README's status line).

pub mod scene;
