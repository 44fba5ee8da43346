//! Particles that come and go (`Particles::edit`): mass and momentum exact, arrays consistent,
//! a refused edit changes nothing, and a transfer's per-particle state (APIC's `C_p`) follows
//! its particle.

use codim::grid::backend::{remap_transfer_state_edited, FluidBackend, MacBackend};
use codim::grid::{Apic, MacGrid};
use codim::particles::{Codim, EditError, Insertion, Origin, ParticleInit, Particles, Removal};
use nalgebra::{Matrix3, Vector3};
use proptest::prelude::*;

fn totals(p: &Particles) -> (f64, Vector3<f64>) {
    let m: f64 = p.m.iter().sum();
    let q: Vector3<f64> = p.m.iter().zip(&p.u).map(|(m, u)| u * *m).sum();
    (m, q)
}

/// Five particles with distinct masses and velocities.
fn five() -> Particles {
    let mut p = Particles::new();
    for i in 0..5 {
        let f = i as f64;
        p.push(ParticleInit {
            x: Vector3::new(f, 0.0, 0.0),
            u: Vector3::new(1.0 + f, -2.0 * f, 0.5),
            m: 1.0 + 0.5 * f,
            r: 0.1,
            codim: if i < 3 { Codim::Volume } else { Codim::Sheet },
        });
    }
    p
}

fn insertion(m: f64, donors: Vec<(usize, f64)>) -> Insertion {
    Insertion {
        particle: ParticleInit {
            x: Vector3::new(0.5, 0.5, 0.0),
            u: Vector3::new(100.0, 0.0, 0.0),
            m,
            r: 0.1,
            codim: Codim::Sheet,
        },
        normal: Vector3::z(),
        thickness: 1e-4,
        area: 0.02,
        donors,
    }
}

#[test]
fn a_removal_hands_its_mass_and_momentum_to_its_heirs() {
    let mut p = five();
    let (m0, q0) = totals(&p);
    let r = p
        .edit(
            &[],
            &[Removal {
                index: 1,
                heirs: vec![(0, 1.0), (2, 3.0)],
            }],
        )
        .expect("edit");
    let (m1, q1) = totals(&p);
    assert!(p.is_consistent() && p.len() == 4);
    assert!((m1 - m0).abs() <= 1e-15 * m0, "mass {m0} → {m1}");
    assert!(
        (q1 - q0).norm() <= 1e-14 * q0.norm(),
        "momentum {q0} → {q1}"
    );
    // Survivors keep their order; particle 1 (1.5 kg) went a quarter to 0, three quarters to 2.
    assert_eq!(
        r.origin,
        vec![
            Origin::Kept(0),
            Origin::Kept(2),
            Origin::Kept(3),
            Origin::Kept(4)
        ]
    );
    assert!((p.m[0] - (1.0 + 0.375)).abs() < 1e-15 && (p.m[1] - (2.0 + 1.125)).abs() < 1e-15);
    assert_eq!(p.x[1], Vector3::new(2.0, 0.0, 0.0));
    assert_eq!((r.removed, r.inserted, r.mass_out), (1, 0, 0.0));
}

#[test]
fn an_insertion_takes_its_mass_and_the_donors_velocity() {
    let mut p = five();
    let before = p.clone();
    let (m0, q0) = totals(&p);
    let r = p
        .edit(&[insertion(0.6, vec![(3, 1.0), (4, 1.0)])], &[])
        .expect("edit");
    let (m1, q1) = totals(&p);
    assert!(p.is_consistent() && p.len() == 6);
    assert!((m1 - m0).abs() <= 1e-15 * m0);
    assert!(
        (q1 - q0).norm() <= 1e-14 * q0.norm(),
        "momentum {q0} → {q1}"
    );
    // The given velocity (100 m/s) is replaced by the donors' mean; donors keep theirs.
    let mean = (before.u[3] + before.u[4]) / 2.0;
    assert!((p.u[5] - mean).norm() < 1e-14);
    assert_eq!((p.u[3], p.u[4]), (before.u[3], before.u[4]));
    assert!((p.m[3] - (before.m[3] - 0.3)).abs() < 1e-15);
    assert_eq!(
        (p.codim[5], p.thickness[5], p.area[5]),
        (Codim::Sheet, 1e-4, 0.02)
    );
    assert_eq!(r.origin[5], Origin::Mixed(vec![(3, 0.5), (4, 0.5)]));
}

#[test]
fn without_heirs_or_donors_mass_leaves_or_arrives_and_is_reported() {
    let mut p = five();
    let (m0, q0) = totals(&p);
    let r = p
        .edit(
            &[insertion(0.25, vec![])],
            &[Removal {
                index: 4,
                heirs: vec![],
            }],
        )
        .expect("edit");
    let (m1, q1) = totals(&p);
    assert!(
        (m0 - m1 - r.mass_out).abs() < 1e-15,
        "{m0} − {m1} vs {}",
        r.mass_out
    );
    assert!((q0 - q1 - r.momentum_out).norm() < 1e-13);
    assert_eq!(r.origin.last(), Some(&Origin::Fresh));
    assert_eq!(p.u[p.len() - 1], Vector3::new(100.0, 0.0, 0.0));
}

#[test]
fn a_refused_edit_changes_nothing() {
    let cases: Vec<(Vec<Insertion>, Vec<Removal>, EditError)> = vec![
        (
            vec![],
            vec![Removal {
                index: 9,
                heirs: vec![],
            }],
            EditError::NoSuchParticle { index: 9, len: 5 },
        ),
        (
            vec![],
            vec![
                Removal {
                    index: 1,
                    heirs: vec![],
                },
                Removal {
                    index: 1,
                    heirs: vec![],
                },
            ],
            EditError::Removed(1),
        ),
        (
            vec![],
            vec![
                Removal {
                    index: 1,
                    heirs: vec![(2, 1.0)],
                },
                Removal {
                    index: 2,
                    heirs: vec![],
                },
            ],
            EditError::Removed(2),
        ),
        (
            vec![insertion(0.5, vec![(1, 1.0)])],
            vec![Removal {
                index: 1,
                heirs: vec![],
            }],
            EditError::Removed(1),
        ),
        (
            vec![],
            vec![Removal {
                index: 1,
                heirs: vec![(2, f64::NAN)],
            }],
            EditError::BadShare {
                index: 2,
                share: f64::NAN,
            },
        ),
        (
            vec![insertion(1.0, vec![(0, 1.0)])],
            vec![],
            EditError::DonorTooLight {
                index: 0,
                asked: 1.0,
                has: 1.0,
            },
        ),
        (
            vec![insertion(-1.0, vec![(4, 1.0)])],
            vec![],
            EditError::BadMass(-1.0),
        ),
    ];
    for (ins, rem, want) in cases {
        let mut p = five();
        let e = p.edit(&ins, &rem).expect_err("refused");
        match (&e, &want) {
            (EditError::BadShare { index: a, .. }, EditError::BadShare { index: b, .. }) => {
                assert_eq!(a, b)
            }
            _ => assert_eq!(e, want),
        }
        assert!(!e.to_string().is_empty());
        let q = five();
        assert_eq!(
            (&p.x, &p.u, &p.m, &p.codim),
            (&q.x, &q.u, &q.m, &q.codim),
            "{e}"
        );
    }
}

/// APIC's `C_p` stays with its particle through a removal and an insertion; the inserted
/// particle gets its donors' mean, a particle joining the grid zeros.
#[test]
fn apic_matrices_follow_their_particles() {
    let grid = MacGrid::new([4, 4, 4], 1.0, Vector3::zeros());
    let mut b = MacBackend::new(grid, Apic::default());
    let mut p = five();
    // Particles 0–2 are volume (on the grid); C_p = (i + 1) I.
    let was: Vec<bool> = p.codim.iter().map(|c| *c == Codim::Volume).collect();
    let c: Vec<f64> = (0..3)
        .flat_map(|i| {
            Matrix3::<f64>::identity()
                .scale(i as f64 + 1.0)
                .as_slice()
                .to_vec()
        })
        .collect();
    b.set_transfer_state(&c).expect("state");
    let mut ins = insertion(0.2, vec![(0, 1.0), (2, 1.0)]);
    ins.particle.codim = Codim::Volume;
    let r = p
        .edit(
            &[ins],
            &[Removal {
                index: 1,
                heirs: vec![(0, 1.0)],
            }],
        )
        .expect("edit");
    // Particle 3 (a skin particle) joins the volume: it starts with zeros.
    p.codim[2] = Codim::Volume;
    let now: Vec<bool> = p.codim.iter().map(|c| *c == Codim::Volume).collect();
    remap_transfer_state_edited(&mut b, &was, &now, &r.origin);
    let st = b.transfer_state();
    let diag: Vec<f64> = st.chunks(9).map(|m| m[0]).collect();
    // After: 0 (kept, C = 1), 2 (kept, C = 3), 3 (now volume, 0), inserted (mean of 1 and 3).
    assert_eq!(diag, vec![1.0, 3.0, 0.0, 2.0]);
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]
    /// Any valid edit (removals with or without heirs, insertions from donors) keeps the mass
    /// and momentum, less what it reports as gone, to rounding.
    #[test]
    fn any_edit_conserves_mass_and_momentum(
        n in 12usize..40,
        seed in any::<u64>(),
        removals in 0usize..5,
        insertions in 0usize..5,
    ) {
        let mut rng = seed;
        let mut next = || { rng = rng.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407); (rng >> 11) as f64 / (1u64 << 53) as f64 };
        let mut p = Particles::new();
        for _ in 0..n {
            p.push(ParticleInit {
                x: Vector3::new(next(), next(), next()),
                u: Vector3::new(next() - 0.5, next() - 0.5, next() - 0.5) * 10.0,
                m: 0.5 + next(),
                r: 0.01,
                codim: Codim::Volume,
            });
        }
        let (m0, q0) = totals(&p);
        // Remove the first `removals`, heirs and donors from the rest.
        let rem: Vec<Removal> = (0..removals).map(|i| Removal {
            index: i,
            heirs: if i % 3 == 2 { vec![] } else { vec![(removals + i, next() + 0.1), (n - 1 - i, next() + 0.1)] },
        }).collect();
        let ins: Vec<Insertion> = (0..insertions).map(|k| {
            let mut s = insertion(0.1 * next() + 0.01, vec![(removals + k, 1.0), (n - 1, 2.0)]);
            s.particle.codim = Codim::Volume;
            s
        }).collect();
        let r = p.edit(&ins, &rem).expect("valid edit");
        let (m1, q1) = totals(&p);
        prop_assert!(p.is_consistent());
        prop_assert_eq!(p.len(), n - removals + insertions);
        prop_assert!((m0 - m1 - r.mass_out).abs() <= 1e-13 * m0);
        prop_assert!((q0 - q1 - r.momentum_out).norm() <= 1e-12 * (1.0 + q0.norm()) * 10.0);
    }
}
