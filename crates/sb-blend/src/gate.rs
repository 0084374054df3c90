//! A gated subgoal (`blend.gate` in `policy.json`): one skill's subgoal is its plain block of the
//! blender's output plus a softmax-gated mix of per-mode candidate offsets,
//!     g = g₀ + Σₘ softmax(ℓ)ₘ cₘ,
//! the network's output being [blender output | c₀ … c_{M−1} (each the skill's goal width) | ℓ].
//!
//! Why: BoxPush's script switches its reaching target between modes (the pushing hand × behind
//! the cube / over it / approaching, or no push). A network fitted to it draws a ramp across each
//! switch, and a ramp costs what the blender loses against its script; a gate that learns the
//! modes can switch (docs/scripted-blenders.md, "Imitating the BoxPush script").
//! `python/skillblender/blend.py`
//! (`apply_gate`) is the training side; tests/test_memory.py pins the two together.

use crate::policy::{BlendSkillMeta, GateMeta};

#[derive(Clone, Debug)]
pub struct Gate {
    /// Where the gated skill's subgoal sits in the blender output, and its width.
    at: usize,
    goal_dim: usize,
    modes: usize,
}

impl Gate {
    pub fn new(meta: &GateMeta, skills: &[BlendSkillMeta]) -> Result<Self, String> {
        let i = skills.iter().position(|s| s.name == meta.skill).ok_or_else(|| {
            let names: Vec<&str> = skills.iter().map(|s| s.name.as_str()).collect();
            format!("the gate's skill {} is not blended (skills: {})", meta.skill, names.join(", "))
        })?;
        if meta.modes < 2 {
            return Err(format!("a gate needs at least 2 modes, got {}", meta.modes));
        }
        let at = skills[..i].iter().map(|s| s.goal_dim).sum();
        Ok(Self { at, goal_dim: skills[i].goal_dim, modes: meta.modes })
    }

    /// Network outputs past the blender's: the candidates and the logits.
    pub fn extra_dim(&self) -> usize {
        self.modes * (self.goal_dim + 1)
    }

    /// Blender output rows [batch × `blend_dim`] from the network's rows [batch × (`blend_dim` +
    /// extra)].
    pub fn apply(&self, net_out: &[f32], batch: usize, blend_dim: usize, out: &mut [f32]) {
        let (w, g, m) = (blend_dim + self.extra_dim(), self.goal_dim, self.modes);
        assert_eq!((net_out.len(), out.len()), (batch * w, batch * blend_dim), "gate buffer size");
        for r in 0..batch {
            let row = &net_out[r * w..(r + 1) * w];
            let dst = &mut out[r * blend_dim..(r + 1) * blend_dim];
            dst.copy_from_slice(&row[..blend_dim]);
            let (candidates, logits) = row[blend_dim..].split_at(m * g);
            let max = logits.iter().copied().fold(f32::NEG_INFINITY, f32::max);
            let sum: f32 = logits.iter().map(|l| (l - max).exp()).sum();
            for (mode, l) in logits.iter().enumerate() {
                let p = (l - max).exp() / sum;
                for k in 0..g {
                    dst[self.at + k] += p * candidates[mode * g + k];
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn skill(name: &str, goal_dim: usize) -> BlendSkillMeta {
        BlendSkillMeta { name: name.into(), dir: String::new(), goal_dim, low: -1.0, high: 1.0 }
    }

    #[test]
    fn the_gated_subgoal_is_its_block_plus_the_softmax_mix_and_nothing_else_changes() {
        let skills = [skill("walk", 1), skill("reach", 2)];
        let gate = Gate::new(&GateMeta { skill: "reach".into(), modes: 2 }, &skills).unwrap();
        assert_eq!(gate.extra_dim(), 6);
        // blender output [walk | reach (2) | 2 logits], then candidates (2 × 2), then gate logits.
        let ln3 = 3f32.ln();
        let net = [0.5, 1.0, 2.0, 7.0, 8.0, 10.0, 20.0, 30.0, 40.0, ln3, 0.0];
        let mut out = [f32::NAN; 5];
        gate.apply(&net, 1, 5, &mut out);
        let expect = [0.5, 1.0 + 0.75 * 10.0 + 0.25 * 30.0, 2.0 + 0.75 * 20.0 + 0.25 * 40.0, 7.0, 8.0];
        for (a, b) in out.iter().zip(expect) {
            assert!((a - b).abs() < 1e-5, "{out:?} against {expect:?}");
        }
        assert!(Gate::new(&GateMeta { skill: "run".into(), modes: 2 }, &skills).unwrap_err().contains("not blended"));
        assert!(Gate::new(&GateMeta { skill: "reach".into(), modes: 1 }, &skills).is_err());
    }
}
