//! All integration tests in one binary (faster to link), one module per concept.

mod unit {
    mod areas;
    mod basis;
    mod capillary;
    mod cli;
    mod couplings;
    mod edit;
    mod energy;
    mod filament;
    mod film_hard_cases;
    mod forces;
    mod frames;
    mod gas;
    mod geo;
    mod grid;
    mod hard_cases;
    mod jets;
    mod joint;
    mod layers;
    mod mesh;
    mod multigrid;
    mod neighbors;
    mod operators;
    mod pipeline;
    mod ply;
    mod precision;
    mod readers;
    mod reseed;
    mod run;
    mod scene;
    mod solvers;
    mod sphere;
    mod surface;
    mod threads;
    mod transitions;
    mod viscous_drop;
    mod weak_tension;
    mod wind;
}
