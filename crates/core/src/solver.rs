//! Sparse LU for the nodal system: one fill-reducing ordering per circuit (faer COLAMD), a numeric
//! factorisation per switching state (faer simplicial LU), the factors copied into flat arrays for a
//! cheap allocation-free solve, and a bounded cache of factorisations keyed by the switching state.

use std::collections::HashMap;

use faer::dyn_stack::{MemBuffer, MemStack};
use faer::perm::PermRef;
use faer::sparse::linalg::colamd;
use faer::sparse::linalg::lu::simplicial::{self, SimplicialLu};
use faer::sparse::{SparseColMatRef, SymbolicSparseColMatRef};

/// Structure of the full nodal matrix (all non-ground unknowns and known-voltage nodes), fixed for a circuit.
#[derive(Debug, Clone)]
pub(crate) struct Pattern {
    /// Number of solved unknowns (free nodes and source branch currents).
    pub n: usize,
    /// Number of value slots.
    pub nslots: usize,
    /// CSC pattern of the solved block (rows sorted).
    pub col_ptr: Vec<usize>,
    pub row_idx: Vec<usize>,
    /// For each CSC entry, the value slot.
    pub csc_slot: Vec<usize>,
    /// Entries coupling solved rows to known-voltage columns: (row, full column, slot).
    pub uk: Vec<(u32, u32, usize)>,
    /// Fill-reducing column order.
    pub col_perm: Vec<usize>,
    pub col_perm_inv: Vec<usize>,
}

/// Collects matrix entry positions during stamping.
#[derive(Debug, Default)]
pub(crate) struct PatternBuilder {
    n: usize,
    nfull: usize,
    slots: HashMap<(u32, u32), usize>,
}

impl PatternBuilder {
    pub fn new(n: usize, nfull: usize) -> Self {
        PatternBuilder {
            n,
            nfull,
            slots: HashMap::new(),
        }
    }

    /// The slot of entry (r, c) in the full matrix, or `None` if it is not needed (ground, or a row of a
    /// known-voltage node).
    pub fn slot(&mut self, r: usize, c: usize) -> Option<usize> {
        if r >= self.n || c >= self.nfull {
            return None;
        }
        let len = self.slots.len();
        Some(*self.slots.entry((r as u32, c as u32)).or_insert(len))
    }

    pub fn finish(self) -> Result<Pattern, usize> {
        let n = self.n;
        let nslots = self.slots.len();
        let mut uu: Vec<(usize, usize, usize)> = Vec::new();
        let mut uk = Vec::new();
        for (&(r, c), &s) in &self.slots {
            if (c as usize) < n {
                uu.push((c as usize, r as usize, s));
            } else {
                uk.push((r, c, s));
            }
        }
        // every unknown gets a diagonal entry so that the pattern is structurally square
        uu.sort_unstable();
        uk.sort_unstable();
        let mut col_ptr = vec![0usize; n + 1];
        for &(c, _, _) in &uu {
            col_ptr[c + 1] += 1;
        }
        for c in 0..n {
            col_ptr[c + 1] += col_ptr[c];
        }
        let row_idx: Vec<usize> = uu.iter().map(|e| e.1).collect();
        let csc_slot: Vec<usize> = uu.iter().map(|e| e.2).collect();
        for c in 0..n {
            if col_ptr[c] == col_ptr[c + 1] {
                return Err(c);
            }
        }
        let mut col_perm = vec![0usize; n];
        let mut col_perm_inv = vec![0usize; n];
        if n > 0 {
            let sym = SymbolicSparseColMatRef::new_checked(n, n, &col_ptr, None, &row_idx);
            let req = colamd::order_scratch::<usize>(n, n, row_idx.len());
            let mut buf = MemBuffer::new(req);
            colamd::order(
                &mut col_perm,
                &mut col_perm_inv,
                sym,
                colamd::Control::default(),
                MemStack::new(&mut buf),
            )
            .map_err(|_| 0usize)?;
        }
        Ok(Pattern {
            n,
            nslots,
            col_ptr,
            row_idx,
            csc_slot,
            uk,
            col_perm,
            col_perm_inv,
        })
    }
}

/// One off-diagonal entry of L or U: `y[r] -= v * y[c]` (U: `y[c]` scaled by `1/U[c,c]` first).
#[derive(Debug, Clone, Copy)]
struct Entry {
    r: u32,
    c: u32,
    v: f64,
}

/// One triangular substitution by rows: row `heads[k].r` is `acc = base[heads[k].s]`, minus its
/// `heads[k].len` terms, the next ones of the stream (`acc -= v * x[c]`, in the order of the
/// column-oriented substitution: ascending columns for L, descending for U), so every row receives
/// the same operations on the same values as column by column, the same bits. The rows are in dependency
/// levels (a row comes after every row it reads), so consecutive rows are independent and the
/// processor overlaps them; each row is one register sum and one store. The rows without terms
/// (level 0) come first, `bare` of them: a plain copy.
#[derive(Debug, Clone, Default)]
struct Rows {
    heads: Vec<RowHead>,
    bare: usize,
    terms: Vec<Term>,
}

/// A term of a row of [`Rows`]: `acc -= v * x[c]`.
#[derive(Debug, Clone, Copy)]
struct Term {
    c: u32,
    v: f64,
}

/// A row of [`Rows`]: the row it finishes, where its base value comes from, its number of terms
/// (the next ones of the stream).
#[derive(Debug, Clone, Copy)]
struct RowHead {
    r: u32,
    s: u32,
    len: u32,
}

impl Rows {
    /// The rows of `entries` (in column order, ascending for L and descending for U: `ascending`),
    /// each row's terms in that order; `src[r]` is row `r`'s base index, `map(c)` the index a term of
    /// column `c` reads.
    fn new(
        entries: &[Entry],
        n: usize,
        ascending: bool,
        src: &[u32],
        map: impl Fn(u32) -> u32,
    ) -> Rows {
        let mut count = vec![0u32; n + 1];
        for e in entries {
            count[e.r as usize + 1] += 1;
        }
        for r in 0..n {
            count[r + 1] += count[r];
        }
        let mut fill = count.clone();
        let mut terms = vec![(0u32, 0.0f64); entries.len()];
        for e in entries {
            let k = &mut fill[e.r as usize];
            terms[*k as usize] = (e.c, e.v);
            *k += 1;
        }
        // level of a row: one after the latest row it reads (L reads lower rows, U higher ones)
        let mut level = vec![0u32; n];
        let order: Vec<usize> = if ascending {
            (0..n).collect()
        } else {
            (0..n).rev().collect()
        };
        for &r in &order {
            let t = terms[count[r] as usize..count[r + 1] as usize]
                .iter()
                .map(|&(c, _)| level[c as usize] + 1)
                .max()
                .unwrap_or(0);
            level[r] = t;
        }
        // by level and, within a level, rows of equal length together (the inner loop's trip count
        // then repeats and its exit branch is predicted): two stable counting sorts, by length and
        // then by level
        let len = |r: usize| (count[r + 1] - count[r]) as usize;
        let rows = counting_sort(&order, len);
        let rows = counting_sort(&rows, |r| level[r] as usize);
        let mut out = Rows {
            bare: (0..n).filter(|&r| count[r] == count[r + 1]).count(),
            heads: Vec::with_capacity(n),
            terms: Vec::with_capacity(entries.len()),
        };
        for r in rows {
            let row = &terms[count[r] as usize..count[r + 1] as usize];
            for &(c, v) in row {
                out.terms.push(Term { c: map(c), v });
            }
            out.heads.push(RowHead {
                r: r as u32,
                s: src[r],
                len: row.len() as u32,
            });
        }
        out
    }

    fn len(&self) -> usize {
        self.terms.len()
    }
}

/// `items` stably sorted by `key` (small integers: one bucket per value up to the largest).
fn counting_sort(items: &[usize], key: impl Fn(usize) -> usize) -> Vec<usize> {
    let top = items.iter().map(|&r| key(r)).max().unwrap_or(0);
    let mut start = vec![0usize; top + 2];
    for &r in items {
        start[key(r) + 1] += 1;
    }
    for k in 0..=top {
        start[k + 1] += start[k];
    }
    let mut out = vec![0usize; items.len()];
    for &r in items {
        let k = &mut start[key(r)];
        out[*k] = r;
        *k += 1;
    }
    out
}

impl Pattern {
    /// The same pattern with a nested-dissection column order instead of COLAMD's.
    pub fn with_nested_dissection(&self) -> Pattern {
        let (perm, inv) = nested_dissection(self.n, &self.col_ptr, &self.row_idx);
        Pattern {
            col_perm: perm,
            col_perm_inv: inv,
            ..self.clone()
        }
    }
}

/// A nested-dissection order of the symmetrised pattern of an `n` x `n` CSC matrix: every connected
/// part is split by a level set of a breadth-first search from a pseudo-peripheral node (its middle
/// level), the two sides are ordered first and the separator last, recursively. On chain-like networks
/// (ladders, feeders) this keeps the elimination tree shallow, so that the substitutions are no longer
/// one long chain of dependent updates. Returns (position -> column, column -> position).
pub(crate) fn nested_dissection(
    n: usize,
    col_ptr: &[usize],
    row_idx: &[usize],
) -> (Vec<usize>, Vec<usize>) {
    // undirected adjacency without self loops
    let mut edges: Vec<(usize, usize)> = Vec::with_capacity(2 * row_idx.len());
    for c in 0..n {
        for &r in &row_idx[col_ptr[c]..col_ptr[c + 1]] {
            if r != c {
                edges.push((r, c));
                edges.push((c, r));
            }
        }
    }
    edges.sort_unstable();
    edges.dedup();
    let mut adj_ptr = vec![0usize; n + 1];
    for &(a, _) in &edges {
        adj_ptr[a + 1] += 1;
    }
    for i in 0..n {
        adj_ptr[i + 1] += adj_ptr[i];
    }
    let adj: Vec<usize> = edges.iter().map(|e| e.1).collect();
    let mut perm = vec![usize::MAX; n];
    // membership stamps and BFS levels
    let mut stamp = vec![0u32; n];
    let mut gen = 0u32;
    let mut level = vec![usize::MAX; n];
    let mut queue: Vec<usize> = Vec::with_capacity(n);
    // work items: (nodes of the part, one past the last position it occupies)
    let mut work: Vec<(Vec<usize>, usize)> = vec![((0..n).collect(), n)];
    while let Some((part, end)) = work.pop() {
        if part.len() <= 8 {
            for (k, &v) in part.iter().enumerate() {
                perm[end - part.len() + k] = v;
            }
            continue;
        }
        gen += 1;
        for &v in &part {
            stamp[v] = gen;
            level[v] = usize::MAX;
        }
        // BFS from `start` inside the part; returns the visited nodes in order (levels in `level`)
        let bfs = |start: usize, level: &mut [usize], queue: &mut Vec<usize>| {
            for &v in queue.iter() {
                level[v] = usize::MAX;
            }
            queue.clear();
            queue.push(start);
            level[start] = 0;
            let mut h = 0;
            while h < queue.len() {
                let v = queue[h];
                h += 1;
                for &w in &adj[adj_ptr[v]..adj_ptr[v + 1]] {
                    if stamp[w] == gen && level[w] == usize::MAX {
                        level[w] = level[v] + 1;
                        queue.push(w);
                    }
                }
            }
        };
        queue.clear();
        bfs(part[0], &mut level, &mut queue);
        if queue.len() < part.len() {
            // disconnected: the component of part[0], then the rest
            let comp: Vec<usize> = queue.clone();
            let rest: Vec<usize> = part
                .iter()
                .copied()
                .filter(|&v| level[v] == usize::MAX)
                .collect();
            let rest_len = rest.len();
            work.push((rest, end));
            work.push((comp, end - rest_len));
            continue;
        }
        // pseudo-peripheral start: the last node reached, searched from again
        let far = *queue.last().expect("non-empty part");
        bfs(far, &mut level, &mut queue);
        let depth = level[*queue.last().expect("non-empty part")];
        if depth < 2 {
            for (k, &v) in part.iter().enumerate() {
                perm[end - part.len() + k] = v;
            }
            continue;
        }
        let mid = depth / 2;
        let sep: Vec<usize> = queue.iter().copied().filter(|&v| level[v] == mid).collect();
        let left: Vec<usize> = queue.iter().copied().filter(|&v| level[v] < mid).collect();
        let right: Vec<usize> = queue.iter().copied().filter(|&v| level[v] > mid).collect();
        for (k, &v) in sep.iter().enumerate() {
            perm[end - sep.len() + k] = v;
        }
        let right_end = end - sep.len();
        let left_end = right_end - right.len();
        work.push((right, right_end));
        work.push((left, left_end));
    }
    let mut inv = vec![0usize; n];
    for (p, &c) in perm.iter().enumerate() {
        inv[c] = p;
    }
    (perm, inv)
}

/// LU factors of one switching state, as two row-by-row substitutions.
///
/// Each triangular solve runs over its rows in dependency levels, each row one register sum of its
/// terms (see [`Rows`]); the arithmetic and its order are those of the column-oriented substitution.
#[derive(Debug, Clone)]
pub(crate) struct Factor {
    /// Strictly lower part of L by rows (permuted row indices; a row's base is `b[row_perm[r]]`).
    l: Rows,
    /// Strictly upper part of U by rows (a row's base is L's result; terms read the solution
    /// `x[col_perm[c]]`, which the row writes at `x[col_perm[r]]`).
    u: Rows,
    u_dinv: Vec<f64>,
    /// Longest dependency chain of a solve (see `critical_path`), computed once.
    depth: usize,
    /// Coupling to known node voltages: rhs[row] -= val * x[col].
    pub uk: Vec<(u32, u32, f64)>,
}

pub(crate) enum FactorError {
    /// Pivot vanished at this unknown (index in the solved block).
    Singular(usize),
}

impl Factor {
    /// Factorise the matrix whose slot values are `vals`.
    pub fn new(p: &Pattern, vals: &[f64]) -> Result<Factor, FactorError> {
        let n = p.n;
        let csc_val: Vec<f64> = p.csc_slot.iter().map(|&s| vals[s]).collect();
        let uk: Vec<(u32, u32, f64)> =
            p.uk.iter()
                .filter(|e| vals[e.2] != 0.0)
                .map(|&(r, c, s)| (r, c, vals[s]))
                .collect();
        if n == 0 {
            return Ok(Factor {
                l: Rows::default(),
                u: Rows::default(),
                u_dinv: vec![],
                depth: 0,
                uk,
            });
        }
        let amax = csc_val.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let sym = SymbolicSparseColMatRef::new_checked(n, n, &p.col_ptr, None, &p.row_idx);
        let a = SparseColMatRef::new(sym, &csc_val);
        let mut row_perm = vec![0usize; n];
        let mut row_perm_inv = vec![0usize; n];
        let mut lu = SimplicialLu::<usize, f64>::new();
        let col_perm = PermRef::new_checked(&p.col_perm, &p.col_perm_inv, n);
        let req = simplicial::factorize_simplicial_numeric_lu_scratch::<usize, f64>(n, n);
        let mut buf = MemBuffer::new(req);
        let res = simplicial::factorize_simplicial_numeric_lu(
            &mut row_perm,
            &mut row_perm_inv,
            &mut lu,
            a,
            col_perm,
            MemStack::new(&mut buf),
        );
        if let Err(e) = res {
            let j = match e {
                faer::sparse::linalg::LuError::SymbolicSingular { index } => index,
                _ => 0,
            };
            return Err(FactorError::Singular(p.col_perm[j.min(n - 1)]));
        }
        let l = lu.l_factor_unsorted();
        let u = lu.u_factor_unsorted();
        let row_perm: Vec<u32> = row_perm.iter().map(|&r| r as u32).collect();
        let col_perm: Vec<u32> = p.col_perm.iter().map(|&c| c as u32).collect();
        let mut u_dinv = Vec::with_capacity(n);
        let mut l_ent: Vec<Entry> = Vec::new();
        let tol = 1e-13 * amax.max(f64::MIN_POSITIVE);
        // U by columns, collected per column and then laid out in descending column order
        let mut u_cols: Vec<(usize, usize)> = Vec::with_capacity(n);
        let mut u_tmp: Vec<Entry> = Vec::new();
        for j in 0..n {
            for (&r, &v) in l.row_idx_of_col_raw(j).iter().zip(l.val_of_col(j)) {
                if r > j && v != 0.0 {
                    l_ent.push(Entry {
                        r: r as u32,
                        c: j as u32,
                        v,
                    });
                }
            }
            let mut diag = 0.0;
            let start = u_tmp.len();
            for (&r, &v) in u.row_idx_of_col_raw(j).iter().zip(u.val_of_col(j)) {
                if r == j {
                    diag = v;
                } else if r < j && v != 0.0 {
                    u_tmp.push(Entry {
                        r: r as u32,
                        c: j as u32,
                        v,
                    });
                }
            }
            u_cols.push((start, u_tmp.len()));
            if diag.abs() <= tol || !diag.is_finite() {
                return Err(FactorError::Singular(p.col_perm[j]));
            }
            u_dinv.push(1.0 / diag);
        }
        let mut u_ent: Vec<Entry> = Vec::with_capacity(u_tmp.len());
        for &(s0, s1) in u_cols.iter().rev() {
            u_ent.extend_from_slice(&u_tmp[s0..s1]);
        }
        Ok(Factor {
            l: Rows::new(&l_ent, n, true, &row_perm, |c| c),
            u: Rows::new(&u_ent, n, false, &col_perm, |c| col_perm[c as usize]),
            u_dinv,
            depth: depth(&l_ent, &u_ent, n),
            uk,
        })
    }

    /// Longest chain of dependent updates through the forward and backward substitution (the
    /// latency bound of a solve, in entries).
    pub fn critical_path(&self) -> usize {
        self.depth
    }

    /// Estimated cost of one solve in units of one independent multiply-subtract: the entries, or the
    /// dependency chain at about four times the latency of an independent update, whichever is larger.
    pub fn solve_cost(&self) -> usize {
        (self.nonzeros()).max(4 * self.depth)
    }

    /// Nonzeros of L + U (unit diagonal of L not counted, diagonal of U counted).
    pub fn nonzeros(&self) -> usize {
        self.l.len() + self.u.len() + self.u_dinv.len()
    }

    /// Solve A x = b; `y` is scratch of length n; the result goes to `x[..n]`.
    #[inline(always)]
    pub fn solve(&self, b: &[f64], y: &mut [f64], x: &mut [f64]) {
        let n = self.u_dinv.len();
        let y = &mut y[..n];
        let x = &mut x[..n];
        // L: y[r] = b[row_perm[r]] - sum L[r, c] y[c] (the rows are in dependency levels: every y[c]
        // read is final)
        let (bare, rows) = self.l.heads.split_at(self.l.bare);
        for h in bare {
            y[h.r as usize] = b[h.s as usize];
        }
        let mut terms = &self.l.terms[..];
        for h in rows {
            let (row, rest) = terms.split_at(h.len as usize);
            let mut acc = b[h.s as usize];
            for t in row {
                acc -= t.v * y[t.c as usize];
            }
            y[h.r as usize] = acc;
            terms = rest;
        }
        // U: x[col_perm[r]] = (y[r] - sum U[r, c] x[col_perm[c]]) / U[r, r]; each x read is final and
        // already scaled, the same product as scaling y[c] on use
        let (bare, rows) = self.u.heads.split_at(self.u.bare);
        for h in bare {
            x[h.s as usize] = y[h.r as usize] * self.u_dinv[h.r as usize];
        }
        let mut terms = &self.u.terms[..];
        for h in rows {
            let (row, rest) = terms.split_at(h.len as usize);
            let mut acc = y[h.r as usize];
            for t in row {
                acc -= t.v * x[t.c as usize];
            }
            x[h.s as usize] = acc * self.u_dinv[h.r as usize];
            terms = rest;
        }
    }
}

/// Longest chain of dependent updates through the forward and backward substitution of the entries
/// of L (ascending columns) and U (descending), in entries.
fn depth(l: &[Entry], u: &[Entry], n: usize) -> usize {
    let mut d = vec![0usize; n];
    for e in l.iter().chain(u) {
        let v = d[e.c as usize] + 1;
        if v > d[e.r as usize] {
            d[e.r as usize] = v;
        }
    }
    d.into_iter().max().unwrap_or(0)
}

/// Bounded cache of factorisations keyed by the switching-state bit vector (least recently used evicted).
#[derive(Debug)]
pub(crate) struct FactorCache {
    map: HashMap<Vec<u64>, usize>,
    pub factors: Vec<Factor>,
    keys: Vec<Vec<u64>>,
    last_use: Vec<u64>,
    clock: u64,
    cap: usize,
}

impl FactorCache {
    pub fn new(cap: usize) -> Self {
        FactorCache {
            map: HashMap::new(),
            factors: Vec::new(),
            keys: Vec::new(),
            last_use: Vec::new(),
            clock: 0,
            cap: cap.max(1),
        }
    }

    pub fn get(&mut self, key: &[u64]) -> Option<usize> {
        let i = *self.map.get(key)?;
        self.clock += 1;
        self.last_use[i] = self.clock;
        Some(i)
    }

    /// Insert a factorisation, evicting the least recently used one when full; returns its slot.
    pub fn insert(&mut self, key: &[u64], f: Factor) -> usize {
        self.clock += 1;
        if self.factors.len() < self.cap {
            self.factors.push(f);
            self.keys.push(key.to_vec());
            self.last_use.push(self.clock);
            let i = self.factors.len() - 1;
            self.map.insert(key.to_vec(), i);
            return i;
        }
        let (i, _) = self
            .last_use
            .iter()
            .enumerate()
            .min_by_key(|(_, &u)| u)
            .expect("cache not empty");
        self.map.remove(&self.keys[i]);
        self.factors[i] = f;
        self.keys[i] = key.to_vec();
        self.last_use[i] = self.clock;
        self.map.insert(key.to_vec(), i);
        i
    }

    pub fn len(&self) -> usize {
        self.factors.len()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The entries (row, column, value) of L and U in the factor's own index space, and the row and
    /// column permutations, read back from the row form.
    #[allow(clippy::type_complexity)]
    fn entries(f: &Factor) -> (Vec<Entry>, Vec<Entry>, Vec<u32>, Vec<u32>) {
        let n = f.u_dinv.len();
        let (mut row_perm, mut col_perm) = (vec![0u32; n], vec![0u32; n]);
        for h in &f.l.heads {
            row_perm[h.r as usize] = h.s;
        }
        for h in &f.u.heads {
            col_perm[h.r as usize] = h.s;
        }
        let mut col_inv = vec![0u32; n];
        for (j, &c) in col_perm.iter().enumerate() {
            col_inv[c as usize] = j as u32;
        }
        let read = |rows: &Rows, map: &dyn Fn(u32) -> u32| {
            let mut out = vec![];
            let mut k = 0;
            for h in &rows.heads {
                for t in &rows.terms[k..k + h.len as usize] {
                    out.push(Entry {
                        r: h.r,
                        c: map(t.c),
                        v: t.v,
                    });
                }
                k += h.len as usize;
            }
            out
        };
        let l = read(&f.l, &|c| c);
        let u = read(&f.u, &|c| col_inv[c as usize]);
        (l, u, row_perm, col_perm)
    }

    /// The column-oriented substitution the row form replaces (reference for bit equality).
    fn solve_by_columns(f: &Factor, b: &[f64]) -> Vec<f64> {
        let n = f.u_dinv.len();
        let (l, u, row_perm, col_perm) = entries(f);
        let mut y: Vec<f64> = row_perm.iter().map(|&r| b[r as usize]).collect();
        for j in 0..n {
            let yj = y[j];
            for e in l.iter().filter(|e| e.c as usize == j) {
                y[e.r as usize] -= e.v * yj;
            }
        }
        for j in (0..n).rev() {
            let yj = y[j] * f.u_dinv[j];
            y[j] = yj;
            for e in u.iter().filter(|e| e.c as usize == j) {
                y[e.r as usize] -= e.v * yj;
            }
        }
        let mut x = vec![0.0; n];
        for (&c, &yj) in col_perm.iter().zip(&y) {
            x[c as usize] = yj;
        }
        x
    }

    #[test]
    fn nested_dissection_is_a_permutation_and_shortens_a_chain() {
        // a path of 200 unknowns (a ladder): COLAMD gives a chain of dependent updates ~2n long
        let n = 200;
        let mut pb = PatternBuilder::new(n, n);
        let mut vals = vec![];
        let mut put = |pb: &mut PatternBuilder, r: usize, c: usize, v: f64| {
            let s = pb.slot(r, c).unwrap();
            if vals.len() <= s {
                vals.resize(s + 1, 0.0);
            }
            vals[s] += v;
        };
        for i in 0..n {
            put(&mut pb, i, i, 2.5);
            if i + 1 < n {
                put(&mut pb, i, i + 1, -1.0);
                put(&mut pb, i + 1, i, -1.0);
            }
        }
        let p = pb.finish().ok().unwrap();
        let nd = p.with_nested_dissection();
        let mut seen = vec![false; n];
        for (pos, &c) in nd.col_perm.iter().enumerate() {
            assert!(!seen[c]);
            seen[c] = true;
            assert_eq!(nd.col_perm_inv[c], pos);
        }
        let fa = Factor::new(&p, &vals).ok().unwrap();
        let fb = Factor::new(&nd, &vals).ok().unwrap();
        assert!(
            fb.critical_path() * 4 < fa.critical_path(),
            "{} vs {}",
            fb.critical_path(),
            fa.critical_path()
        );
        // the same solution
        let b: Vec<f64> = (0..n).map(|i| (i as f64 * 0.37).sin()).collect();
        let (mut y, mut xa, mut xb) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
        fa.solve(&b, &mut y, &mut xa);
        fb.solve(&b, &mut y, &mut xb);
        for i in 0..n {
            assert!(
                (xa[i] - xb[i]).abs() <= 1e-12 * xa[i].abs().max(1.0),
                "x[{i}]"
            );
        }
    }

    #[test]
    fn flat_solve_is_bit_identical_to_column_substitution() {
        // random sparse nodal-like matrices (diagonally weighted, some zero diagonals needing pivots)
        let mut seed = 0x2545_F491_4F6C_DD1Du64;
        let mut rnd = || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            (seed >> 11) as f64 / (1u64 << 53) as f64
        };
        for n in [3usize, 8, 20, 60] {
            let mut pb = PatternBuilder::new(n, n);
            let mut vals = vec![];
            let put = |pb: &mut PatternBuilder, vals: &mut Vec<f64>, r: usize, c: usize, v| {
                let s = pb.slot(r, c).unwrap();
                if vals.len() <= s {
                    vals.resize(s + 1, 0.0);
                }
                vals[s] += v;
            };
            for i in 0..n {
                let d = if i % 7 == 3 { 0.0 } else { 4.0 + rnd() };
                put(&mut pb, &mut vals, i, i, d);
            }
            for _ in 0..3 * n {
                let (r, c) = ((rnd() * n as f64) as usize, (rnd() * n as f64) as usize);
                if r != c {
                    let v = rnd() - 0.5;
                    put(&mut pb, &mut vals, r, c, v);
                    put(&mut pb, &mut vals, c, r, v + 0.25);
                }
            }
            let p = pb.finish().ok().unwrap();
            let Ok(f) = Factor::new(&p, &vals) else {
                continue;
            };
            let b: Vec<f64> = (0..n).map(|_| rnd() * 100.0 - 50.0).collect();
            let (mut y, mut x) = (vec![0.0; n], vec![0.0; n]);
            f.solve(&b, &mut y, &mut x);
            let want = solve_by_columns(&f, &b);
            for k in 0..n {
                assert_eq!(x[k].to_bits(), want[k].to_bits(), "n = {n}, x[{k}]");
            }
            // the rows in dependency levels: every row is written once, before any row reads it,
            // each L row's terms in ascending columns and each U row's in descending ones
            let (l, u, _, _) = entries(&f);
            for (rows, stream, ascending) in [(&f.l, &l, true), (&f.u, &u, false)] {
                assert_eq!(rows.heads.len(), n);
                for (j, h) in rows.heads.iter().enumerate() {
                    assert_eq!(j < rows.bare, h.len == 0, "n = {n}: bare rows first");
                }
                let mut written = vec![false; n];
                let mut k = 0;
                for h in &rows.heads {
                    let terms = &stream[k..k + h.len as usize];
                    for e in terms {
                        assert!(written[e.c as usize], "n = {n}: row {} read early", e.c);
                    }
                    assert!(terms.windows(2).all(|w| (w[0].c < w[1].c) == ascending));
                    assert!(!written[h.r as usize]);
                    written[h.r as usize] = true;
                    k += h.len as usize;
                }
            }
        }
    }

    #[test]
    fn counting_sorts_are_the_stable_sort_by_level_and_length() {
        let items: Vec<usize> = (0..50).map(|i| (i * 37) % 50).collect();
        let (level, len) = (|r: usize| (r * 7) % 5, |r: usize| (r * 3) % 4);
        let got = counting_sort(&counting_sort(&items, len), level);
        let mut want = items.clone();
        want.sort_by_key(|&r| (level(r), len(r)));
        assert_eq!(got, want);
        assert!(counting_sort(&[], level).is_empty());
    }

    #[test]
    fn factor_solves_like_dense() {
        // a small unsymmetric matrix with a zero diagonal entry (needs pivoting)
        let a = [
            [4.0, 1.0, 0.0, 1.0],
            [1.0, 0.0, 2.0, 0.0],
            [0.0, 2.0, 5.0, 1.0],
            [1.0, 0.0, 1.0, 3.0],
        ];
        let mut pb = PatternBuilder::new(4, 4);
        let mut vals = vec![];
        for (r, row) in a.iter().enumerate() {
            for (c, &v) in row.iter().enumerate() {
                if v != 0.0 || r == c {
                    let s = pb.slot(r, c).unwrap();
                    if vals.len() <= s {
                        vals.resize(s + 1, 0.0);
                    }
                    vals[s] += v;
                }
            }
        }
        let p = pb.finish().ok().unwrap();
        let f = Factor::new(&p, &vals).ok().unwrap();
        let xs = [1.0, -2.0, 3.0, 0.5];
        let b: Vec<f64> = (0..4)
            .map(|r| (0..4).map(|c| a[r][c] * xs[c]).sum())
            .collect();
        let mut y = vec![0.0; 4];
        let mut x = vec![0.0; 4];
        f.solve(&b, &mut y, &mut x);
        for k in 0..4 {
            assert!((x[k] - xs[k]).abs() < 1e-12, "x = {x:?}");
        }
    }
}
