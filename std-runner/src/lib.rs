pub mod envs;
