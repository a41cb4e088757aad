//! Switching at the engine level: commands due at the present time, the factorisation cache
//! (look-up by the switching key, connectivity check and numeric factorisation on a miss) and the
//! choice of the column ordering at build. Event detection itself is the switch family's.

use std::time::Instant;

use super::dense::Uf;
use super::profile::PH_SWITCHING;
use super::{Engine, StepErr};
use crate::solver::{Factor, FactorCache, FactorError, Pattern};

/// The conductance matrix and its factorisations.
#[derive(Debug)]
pub(crate) struct Factorisation {
    /// Sparsity pattern and column order.
    pub pattern: Pattern,
    /// Constant stamps (everything but the switches), per slot.
    pub base_vals: Vec<f64>,
    /// The values of the present switching state (scratch of a factorisation).
    pub vals: Vec<f64>,
    /// Topology edges without switches (MNA indices).
    pub edges: Vec<(u32, u32)>,
    /// Factorisations by switching key.
    pub cache: FactorCache,
    /// The active factorisation in `cache`.
    pub active: usize,
    /// The key of the active factorisation.
    pub active_key: Vec<u64>,
    /// The present switching state's key: the switches' words, then one word per saturable
    /// inductor (its segment); made by `ensure_factor`.
    pub key: Vec<u64>,
}

impl Factorisation {
    /// No factorisation yet; a cache of `cache_size` for keys of `nwords` words.
    pub(crate) fn new(
        pattern: Pattern,
        base_vals: Vec<f64>,
        edges: Vec<(u32, u32)>,
        cache_size: usize,
        nwords: usize,
    ) -> Self {
        Factorisation {
            vals: vec![0.0; pattern.nslots],
            pattern,
            base_vals,
            edges,
            cache: FactorCache::new(cache_size),
            active: usize::MAX,
            active_key: vec![u64::MAX; nwords],
            key: vec![0; nwords],
        }
    }

    /// The active factorisation.
    #[inline]
    pub(crate) fn active(&self) -> &Factor {
        &self.cache.factors[self.active]
    }
}

impl Engine {
    /// Keep COLAMD's column order unless a nested-dissection order makes the initial state's solve
    /// clearly cheaper (chain-like networks of 64 unknowns or more: a shorter chain of dependent
    /// updates; see `Factor::solve_cost`). Decided once, at build.
    pub(super) fn choose_ordering(&mut self) {
        if self.nu < 64 {
            return;
        }
        let fa = &mut self.fact;
        let alt = fa.pattern.with_nested_dissection();
        let Ok(f) = Factor::new(&alt, &fa.vals) else {
            return;
        };
        self.stats.factorisations += 1;
        let cur = fa.cache.factors[fa.active].solve_cost();
        if 4 * f.solve_cost() < 3 * cur {
            fa.pattern = alt;
            fa.cache = FactorCache::new(self.opts.cache_size);
            fa.active = fa.cache.insert(&fa.key, f);
        }
    }

    /// Make the factorisation of the current switching state active (cache lookup or new factorisation).
    pub(super) fn ensure_factor(&mut self) -> Result<(), StepErr> {
        let fa = &mut self.fact;
        let nsw = self.switches.key.len();
        fa.key[..nsw].copy_from_slice(&self.switches.key);
        self.sat.write_key(&mut fa.key[nsw..]);
        if fa.key == fa.active_key {
            return Ok(());
        }
        if let Some(i) = fa.cache.get(&fa.key) {
            fa.active = i;
            fa.active_key.copy_from_slice(&fa.key);
            self.stats.cache_hits += 1;
            return Ok(());
        }
        // a miss: timed exactly, and excluded from the sampled phases
        self.prof.lap(PH_SWITCHING);
        let t0 = Instant::now();
        let r = self.factorise_current();
        self.stats.phases.factorise_ns += t0.elapsed().as_nanos() as u64;
        self.prof.skip();
        r
    }

    /// Check connectivity and factorise the current switching state into the cache.
    fn factorise_current(&mut self) -> Result<(), StepErr> {
        // connectivity under this state
        let ntot = self.ng + 1;
        let mut uf = Uf::new(ntot);
        for &(a, b) in &self.fact.edges {
            if self.is_node(a) && self.is_node(b) {
                uf.union(a as usize, b as usize);
            }
        }
        let sw = &self.switches;
        for k in 0..sw.len() {
            if sw.conductance(k) > 0.0 {
                uf.union(sw.a[k] as usize, sw.b[k] as usize);
            }
        }
        // (the saturable inductors always conduct: their edges are in `edges`)
        // known nodes are tied to ground through their sources
        for k in &self.known.list {
            uf.union(k.node as usize, self.ng);
        }
        // supernode members to their roots (also through the source edges; the offsets are no nodes)
        for o in &self.supernodes.members {
            uf.union(o.node as usize, o.root as usize);
        }
        let gr = uf.find(self.ng);
        let floating: Vec<String> = (0..self.ng)
            .filter(|&i| self.is_node(i as u32) && uf.find(i) != gr)
            .map(|i| self.names[i].clone())
            .collect();
        if !floating.is_empty() {
            return Err(StepErr::Singular(floating));
        }
        let fa = &mut self.fact;
        fa.vals.copy_from_slice(&fa.base_vals);
        self.switches.stamp_values(&mut fa.vals);
        self.sat.stamp_values(&mut fa.vals);
        let f = Factor::new(&fa.pattern, &fa.vals)
            .map_err(|FactorError::Singular(i)| StepErr::Singular(vec![self.names[i].clone()]))?;
        fa.active = fa.cache.insert(&fa.key, f);
        fa.active_key.copy_from_slice(&fa.key);
        self.stats.factorisations += 1;
        Ok(())
    }

    /// Whether MNA index `i` is a node (not an MNA branch current, not a supernode offset).
    fn is_node(&self, i: u32) -> bool {
        // the branch currents (MNA sources', then E and H sources') follow the free nodes
        !((self.nfree as u32..self.nu as u32).contains(&i) || self.supernodes.offvals.contains(&i))
    }

    /// Apply commands due at or before the current time (gate commands, breaker toggles) and make
    /// the new state's factorisation active. With `initial`, also settle the initial states (no
    /// damping trigger).
    pub(super) fn apply_due(&mut self, _initial: bool) -> Result<bool, StepErr> {
        let eps = 1e-9 * self.dt;
        let changed = self.switches.apply_due(self.t, eps);
        if changed {
            self.ensure_factor()?;
        }
        Ok(changed)
    }
}
