//! Materials: the bulk properties of particles and walls.

use crate::error::{positive, DemError, Result};

/// Index of a material in a [`MaterialSet`]; stable for the life of a simulation.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, serde::Serialize, serde::Deserialize)]
pub struct MaterialId(pub u32);

/// Bulk properties of a material.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Material {
    /// Density ρ, kg/m³.
    pub density: f64,
    /// Young's modulus E, Pa. `f64::INFINITY` is a rigid material (walls only).
    pub youngs_modulus: f64,
    /// Poisson ratio ν, dimensionless, in (−1, 0.5).
    pub poisson_ratio: f64,
}

impl Material {
    /// Builds a material, refusing non-physical values with the parameter's name.
    pub fn new(density: f64, youngs_modulus: f64, poisson_ratio: f64) -> Result<Self> {
        positive("density", density)?;
        if youngs_modulus.is_nan() || youngs_modulus <= 0.0 {
            return Err(DemError::param("youngs_modulus", youngs_modulus, "must be > 0 (inf is allowed for rigid walls)"));
        }
        if !(poisson_ratio > -1.0 && poisson_ratio < 0.5) {
            return Err(DemError::param("poisson_ratio", poisson_ratio, "must lie in (-1, 0.5)"));
        }
        Ok(Material { density, youngs_modulus, poisson_ratio })
    }

    /// Shear modulus G = E / (2(1+ν)), Pa.
    pub fn shear_modulus(&self) -> f64 {
        self.youngs_modulus / (2.0 * (1.0 + self.poisson_ratio))
    }

    /// `(1−ν²)/E`, this material's share of 1/E*. Zero for a rigid material.
    pub fn normal_compliance(&self) -> f64 {
        (1.0 - self.poisson_ratio * self.poisson_ratio) / self.youngs_modulus
    }

    /// `2(2−ν)(1+ν)/E`, this material's share of 1/G*. Zero for a rigid material.
    pub fn shear_compliance(&self) -> f64 {
        2.0 * (2.0 - self.poisson_ratio) * (1.0 + self.poisson_ratio) / self.youngs_modulus
    }

    /// Whether the material is rigid (E = ∞).
    pub fn is_rigid(&self) -> bool {
        self.youngs_modulus.is_infinite()
    }
}

/// Effective moduli of a pair of materials (SPEC §2).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EffectiveModuli {
    /// E* = [(1−ν_i²)/E_i + (1−ν_j²)/E_j]⁻¹, Pa.
    pub youngs: f64,
    /// G* = [2(2−ν_i)(1+ν_i)/E_i + 2(2−ν_j)(1+ν_j)/E_j]⁻¹, Pa.
    pub shear: f64,
    /// √(4G*/E*) = √(S_t/S_n): the ratio of the tangential to the normal dashpot of
    /// Hertz–Mindlin, kept so the force loop does not take this root per contact.
    pub damping_ratio_t: f64,
}

impl EffectiveModuli {
    /// Effective moduli of two materials. Errors if both are rigid.
    pub fn of(a: &Material, b: &Material) -> Result<Self> {
        let cn = a.normal_compliance() + b.normal_compliance();
        let cs = a.shear_compliance() + b.shear_compliance();
        if cn <= 0.0 || cs <= 0.0 {
            return Err(DemError::param("youngs_modulus", "inf", "two rigid materials cannot be in contact"));
        }
        let (youngs, shear) = (1.0 / cn, 1.0 / cs);
        Ok(EffectiveModuli { youngs, shear, damping_ratio_t: (4.0 * shear / youngs).sqrt() })
    }
}

/// All materials of a simulation, indexed by [`MaterialId`].
#[derive(Debug, Clone, Default, serde::Serialize, serde::Deserialize)]
pub struct MaterialSet {
    materials: Vec<Material>,
}

impl MaterialSet {
    /// Adds a material and returns its id.
    pub fn insert(&mut self, m: Material) -> MaterialId {
        self.materials.push(m);
        MaterialId(self.materials.len() as u32 - 1)
    }

    /// The material with this id, or a parameter error naming `name`.
    pub fn get(&self, id: MaterialId, name: &str) -> Result<&Material> {
        self.materials.get(id.0 as usize).ok_or_else(|| DemError::param(name, id.0, format!("unknown material id (have {})", self.materials.len())))
    }

    /// Number of materials.
    pub fn len(&self) -> usize {
        self.materials.len()
    }

    /// Whether there are no materials.
    pub fn is_empty(&self) -> bool {
        self.materials.is_empty()
    }

    /// Iterates over `(id, material)`.
    pub fn iter(&self) -> impl Iterator<Item = (MaterialId, &Material)> {
        self.materials.iter().enumerate().map(|(i, m)| (MaterialId(i as u32), m))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn effective_moduli_of_equal_materials_and_rigid_wall() {
        let m = Material::new(2500.0, 1e7, 0.25).unwrap();
        let r = Material::new(1.0, f64::INFINITY, 0.3).unwrap();
        let pp = EffectiveModuli::of(&m, &m).unwrap();
        assert!((pp.youngs - 1e7 / (2.0 * (1.0 - 0.0625))).abs() < 1e-6);
        let pw = EffectiveModuli::of(&m, &r).unwrap();
        assert!((pw.youngs - 1e7 / (1.0 - 0.0625)).abs() < 1e-6);
        // G* for a rigid partner: G/(2−ν).
        assert!((pw.shear - m.shear_modulus() / (2.0 - 0.25)).abs() < 1e-6);
        assert!(EffectiveModuli::of(&r, &r).is_err());
    }

    #[test]
    fn bad_material_values_are_named() {
        for (d, e, nu, name) in
            [(0.0, 1e7, 0.2, "density"), (1.0, -1.0, 0.2, "youngs_modulus"), (1.0, 1e7, 0.5, "poisson_ratio"), (1.0, 1e7, -1.0, "poisson_ratio")]
        {
            match Material::new(d, e, nu) {
                Err(DemError::Parameter { name: n, .. }) => assert_eq!(n, name),
                other => panic!("expected error for {name}, got {other:?}"),
            }
        }
    }
}
