//! The references' `sample` functions run at every control step inside a host's process: they
//! must not allocate. This test counts allocations with its own global allocator, so it lives in
//! a binary of its own.

use control::reference::{Circle, WaypointPath};

mod alloc_count {
    use std::alloc::{GlobalAlloc, Layout, System};
    use std::cell::Cell;

    pub struct Counting;
    std::thread_local! {
        pub static COUNT: Cell<usize> = const { Cell::new(0) };
    }
    unsafe impl GlobalAlloc for Counting {
        unsafe fn alloc(&self, l: Layout) -> *mut u8 {
            let _ = COUNT.try_with(|c| c.set(c.get() + 1));
            System.alloc(l)
        }
        unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
            System.dealloc(p, l)
        }
        unsafe fn realloc(&self, p: *mut u8, l: Layout, n: usize) -> *mut u8 {
            let _ = COUNT.try_with(|c| c.set(c.get() + 1));
            System.realloc(p, l, n)
        }
    }
    #[global_allocator]
    static GLOBAL: Counting = Counting;

    pub fn count() -> usize {
        COUNT.with(|c| c.get())
    }
}

#[test]
fn reference_sample_is_cheap_and_allocation_free() {
    let pts: Vec<(f64, f64)> = (0..2000)
        .map(|i| {
            let u = i as f64 * 0.5;
            (u * 3.0, 10.0 * (0.3 * u).sin())
        })
        .collect();
    let p = WaypointPath::new(&pts, 5.0, 1.0, 0.5).unwrap();
    let c = Circle::paper();
    let _ = p.sample(1.0); // initialise the quadrature table
    let n = 100_000;
    let before = alloc_count::count();
    let start = std::time::Instant::now();
    let mut acc = 0.0;
    for k in 0..n {
        let t = p.duration() * (k as f64 * 0.618_033_988_749).fract();
        let s = p.sample(t);
        acc += s.x + s.omega_dot + c.sample(t).y;
    }
    let per = start.elapsed().as_secs_f64() / n as f64;
    let allocs = alloc_count::count() - before;
    assert!(acc.is_finite());
    assert_eq!(allocs, 0, "sample allocated {allocs} times");
    // Reported, not asserted (shared machines are noisy): a control step is 1 ms, a sample
    // a fraction of a microsecond.
    eprintln!("WaypointPath::sample + Circle::sample: {:.3} us", per * 1e6);
}
