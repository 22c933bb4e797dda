//! How we read the paper's equations, as a report section.

use super::*;

/// How we read the paper's equations (for the report), for the `plant` used.
pub fn equations_section(plant: PlantKind) -> Section {
    equations_section_inner(plant, None)
}

/// [`equations_section`] plus Theorem 1's interval evaluated at the run's sample time (s).
pub fn equations_section_at(plant: PlantKind, sample_time: f64) -> Section {
    equations_section_inner(plant, Some(sample_time))
}

fn equations_section_inner(plant: PlantKind, sample_time: Option<f64>) -> Section {
    let bound = match sample_time {
        None => String::new(),
        Some(t) => match sightline_sim::control::theorem1_bounds(t) {
            Some((lo, hi)) => format!(
                " At this run's T = {t} s, Theorem 1 admits {} < G < {hi}.",
                fmt_num(Some(lo))
            ),
            None => format!(" At this run's T = {t} s, Theorem 1 admits no G."),
        },
    };
    Section::new("How the equations are read")
        .list([
            "Error: e_k = y_k − A_{d,k} with y_k = A(θ_k) (physical plant) or the Euler state x₂ \
             (paper-literal plant). Samples k = 0..N: errors e_0..e_N, commands u_0..u_{N−1}."
                .to_string(),
            "e-reading (default): x₂ in eqs. (11) and (15) is read as the error e_{A,k}; only then \
             does eq. (17) follow from (15), and only for the tangent component (J J⁺ = I − A Aᵀ \
             for a 3×2 Jacobian). The literal reading (x₂ = A) is an option; with z_0 = −e_0 its \
             first step moves the wrong way."
                .to_string(),
            "Sliding variable s_k = e_k + z_k with z_{k+1} = z_k − T G e_k and z_0 = −e_0, so s_0 = 0."
                .to_string(),
            "Disturbance estimate (eq. 16): d̂_k = A_{d,k} − A_{d,k−1}, with d̂_0 = 0 \
             (A_{d,−1} := A_{d,0})."
                .to_string(),
            "Gain K = (T − 1) G (Theorem 1). Theorem 1: the nominal per-axis loop \
             [[TG − K, −1], [−TG, 1]] has characteristic polynomial z² − (1+G) z + G(1−T); Jury \
             gives 2/(T−2) < G < 0 for T < 2 (T = 0.22: −1.1236 < G < 0; G = −0.5 gives \
             eigenvalues 0.9227 and −0.4227)."
                .to_string(),
            "Identity: with K = (T−1)G, DISMC is a velocity-level PI plus reference-rate \
             feed-forward plus a constant bias, u_k = J⁺[−((1−G)/T) e_k + G Σ_{j<k} e_j + e_0/T + \
             d̂_k/T]. There is no switching term, so nothing chatters, and no sliding motion is \
             enforced (s_{k+1} = φ_k − K e_k)."
                .to_string(),
            "PID as printed in Section 4: u_k = u_{k−1} − J⁺[Kp T e_k + (Ki/T)(e_k − 2e_{k−1} + \
             e_{k−2}) + Kd (e_k − e_{k−1})], zero history at k = 0. In textbook velocity form the \
             printed gains 15, 0.5, 1 act as Kp_eff = 1, Ki_eff = 15 s⁻¹, Kd_eff = 0.5 s."
                .to_string(),
            "Plants: physical (default) θ_{k+1} = θ_k + T(u_k + J_k⁺ γ_k), A = f(θ) exactly; \
             paper-literal: the Euler model (9), θ_{k+1} = θ_k + T u_k, x₂_{k+1} = x₂_k + T J_k u_k \
             + T γ_k, the controller sees x₂ (it leaves the unit sphere)."
                .to_string(),
        ])
        .paragraph(format!("This run uses the {plant} plant.{bound}"))
}
