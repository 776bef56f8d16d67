//! The (2,3) pebble game with rigid components (Jacobs & Hendrickson, J. Comput. Phys. 137, 1997).
//!
//! Every vertex starts with two pebbles. An independent edge is covered by one pebble of one of
//! its ends and directed away from it; an edge `u–v` can be inserted iff four pebbles can be
//! gathered on `u` and `v` by moving pebbles back along directed paths. By Laman's theorem the
//! inserted edges are exactly a maximal independent set of the generic rigidity matroid in the
//! plane.
//!
//! Rigid components are kept as they change: an edge is redundant exactly when its ends already
//! lie in one rigid component, which is answered without any search. After an insertion of
//! `u–v` (which leaves three pebbles on `u`, `v`), a vertex belongs to the component of `u–v` iff
//! it cannot reach a free pebble elsewhere; one breadth-first search backwards from the free
//! pebbles finds all of them in O(n + m). Components overlap in at most one vertex, so every old
//! component that shares two vertices with the new one is swallowed by it.
//!
//! Cost: an independent insertion is O(n + m) (at most four pebble searches and one component
//! search), a redundant edge O(number of components at its end). A whole edge list costs
//! O(n · r + m) for r ≤ 2n − 3 independent edges.

/// The game's state: directed independent edges, free pebbles and rigid components.
#[derive(Debug, Clone)]
pub(crate) struct PebbleGame {
    n: usize,
    free: Vec<u8>,
    out: Vec<Vec<u32>>,
    inn: Vec<Vec<u32>>,
    /// Per component: membership bits (empty once swallowed).
    bits: Vec<Vec<u64>>,
    /// Per component: the caller's ids of its independent edges, in insertion order.
    edges: Vec<Vec<usize>>,
    /// Per vertex: components containing it (swallowed ones are pruned lazily).
    comp_of: Vec<Vec<u32>>,
    independent: usize,
    // Scratch.
    mark: Vec<u32>,
    stamp: u32,
    parent: Vec<u32>,
    stack: Vec<u32>,
    count: Vec<u32>,
}

const NONE: u32 = u32::MAX;

impl PebbleGame {
    /// A game on `n` vertices without edges.
    pub(crate) fn new(n: usize) -> Self {
        Self {
            n,
            free: vec![2; n],
            out: vec![Vec::new(); n],
            inn: vec![Vec::new(); n],
            bits: Vec::new(),
            edges: Vec::new(),
            comp_of: vec![Vec::new(); n],
            independent: 0,
            mark: vec![0; n],
            stamp: 0,
            parent: vec![NONE; n],
            stack: Vec::new(),
            count: Vec::new(),
        }
    }

    /// Number of independent edges inserted.
    pub(crate) fn independent(&self) -> usize {
        self.independent
    }

    fn alive(&self, c: u32) -> bool {
        !self.bits[c as usize].is_empty()
    }

    fn has(&self, c: u32, v: usize) -> bool {
        self.bits[c as usize][v / 64] >> (v % 64) & 1 == 1
    }

    /// A rigid component that contains both `u` and `v`, if any.
    pub(crate) fn common_component(&self, u: usize, v: usize) -> Option<usize> {
        self.comp_of[u].iter().find(|&&c| self.alive(c) && self.has(c, v)).map(|&c| c as usize)
    }

    /// The caller's ids of the independent edges of component `c`.
    pub(crate) fn component_edges(&self, c: usize) -> &[usize] {
        &self.edges[c]
    }

    /// Inserts edge `id` = `u–v` if it is independent of the edges so far; otherwise returns the
    /// rigid component that already holds both ends.
    pub(crate) fn insert(&mut self, u: usize, v: usize, id: usize) -> Result<(), Option<usize>> {
        if let Some(c) = self.common_component(u, v) {
            return Err(Some(c));
        }
        while usize::from(self.free[u]) + usize::from(self.free[v]) < 4 {
            let (x, other) = if self.free[u] < 2 { (u, v) } else { (v, u) };
            if !self.find_pebble(x, other) {
                // Not reachable when the components are right; kept as a safe answer.
                debug_assert!(false, "pebble game: {u}–{v} outside every component but blocked");
                return Err(None);
            }
        }
        self.free[u] -= 1;
        self.out[u].push(v as u32);
        self.inn[v].push(u as u32);
        self.independent += 1;
        self.update_component(u, v, id);
        Ok(())
    }

    fn next_stamp(&mut self) -> u32 {
        self.stamp = self.stamp.wrapping_add(1);
        if self.stamp == 0 {
            self.mark.fill(0);
            self.stamp = 1;
        }
        self.stamp
    }

    /// Brings one free pebble to `x` along a directed path that avoids `pinned`.
    fn find_pebble(&mut self, x: usize, pinned: usize) -> bool {
        let s = self.next_stamp();
        self.mark[x] = s;
        self.mark[pinned] = s;
        self.parent[x] = NONE;
        self.stack.clear();
        self.stack.push(x as u32);
        let mut found = NONE;
        'search: while let Some(a) = self.stack.pop() {
            for k in 0..self.out[a as usize].len() {
                let b = self.out[a as usize][k];
                if self.mark[b as usize] == s {
                    continue;
                }
                self.mark[b as usize] = s;
                self.parent[b as usize] = a;
                if self.free[b as usize] > 0 {
                    found = b;
                    break 'search;
                }
                self.stack.push(b);
            }
        }
        if found == NONE {
            return false;
        }
        // Reverse the path x → … → found: the pebble moves back to x.
        self.free[found as usize] -= 1;
        let mut b = found;
        while self.parent[b as usize] != NONE {
            let a = self.parent[b as usize];
            self.reverse(a as usize, b as usize);
            b = a;
        }
        self.free[x] += 1;
        true
    }

    /// Turns the directed edge a → b into b → a.
    fn reverse(&mut self, a: usize, b: usize) {
        let remove = |list: &mut Vec<u32>, x: usize| {
            if let Some(p) = list.iter().position(|&y| y as usize == x) {
                list.swap_remove(p);
            }
        };
        remove(&mut self.out[a], b);
        remove(&mut self.inn[b], a);
        self.out[b].push(a as u32);
        self.inn[a].push(b as u32);
    }

    /// Finds the rigid component of the just inserted edge `u–v` and swallows the old ones it
    /// contains.
    fn update_component(&mut self, u: usize, v: usize, id: usize) {
        // Vertices that can reach a free pebble other than the three on u, v are not rigidly
        // attached to u–v: mark them by a backward search from those pebbles.
        let s = self.next_stamp();
        self.stack.clear();
        for w in 0..self.n {
            if w != u && w != v && self.free[w] > 0 {
                self.mark[w] = s;
                self.stack.push(w as u32);
            }
        }
        while let Some(b) = self.stack.pop() {
            for k in 0..self.inn[b as usize].len() {
                let a = self.inn[b as usize][k] as usize;
                if self.mark[a] != s {
                    self.mark[a] = s;
                    self.stack.push(a as u32);
                }
            }
        }
        let members: Vec<usize> = (0..self.n).filter(|&w| self.mark[w] != s || w == u || w == v).collect();
        let new = self.bits.len() as u32;
        self.count.resize(self.bits.len() + 1, 0);
        let mut touched = Vec::new();
        for &w in &members {
            for &c in &self.comp_of[w] {
                if !self.bits[c as usize].is_empty() {
                    if self.count[c as usize] == 0 {
                        touched.push(c);
                    }
                    self.count[c as usize] += 1;
                }
            }
        }
        let mut edges = Vec::new();
        for &c in &touched {
            if self.count[c as usize] >= 2 {
                edges.append(&mut self.edges[c as usize]);
                self.bits[c as usize] = Vec::new();
            }
            self.count[c as usize] = 0;
        }
        edges.push(id);
        let mut bits = vec![0u64; self.n.div_ceil(64)];
        for &w in &members {
            bits[w / 64] |= 1 << (w % 64);
        }
        self.bits.push(bits);
        self.edges.push(edges);
        for &w in &members {
            let bits = &self.bits;
            self.comp_of[w].retain(|&c| !bits[c as usize].is_empty());
            self.comp_of[w].push(new);
        }
    }
}
