//! "No allocation per frame in steady state": a counting global allocator proves it.

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

use sightline_vision::{
    ChannelOrder, ColorSpec, Morphology, Segmenter, SegmenterOptions, SelectPolicy, Window,
};

struct Counting;
static ALLOCS: AtomicUsize = AtomicUsize::new(0);

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        ALLOCS.fetch_add(1, Ordering::SeqCst);
        unsafe { System.alloc(l) }
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        unsafe { System.dealloc(p, l) }
    }
    unsafe fn realloc(&self, p: *mut u8, l: Layout, n: usize) -> *mut u8 {
        ALLOCS.fetch_add(1, Ordering::SeqCst);
        unsafe { System.realloc(p, l, n) }
    }
}

#[global_allocator]
static A: Counting = Counting;

#[test]
fn steady_state_frames_do_not_allocate() {
    let img = image::open(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../data/opencv-color-samples/smarties.png"
    ))
    .unwrap()
    .to_rgb8();
    let (w, h) = img.dimensions();
    let spec =
        ColorSpec::parse(&["0,100,100:10,255,255", "170,100,100:179,255,255"], false).unwrap();
    let opts = SegmenterOptions {
        morphology: Morphology { open: 1, close: 2 },
        min_area: 0,
    };
    let mut seg = Segmenter::with_options(spec, opts).unwrap();
    // Warm-up frame grows the buffers.
    seg.detect_rgb(img.as_raw(), w, h, &SelectPolicy::Ball)
        .unwrap();
    seg.detect_window(
        img.as_raw(),
        w,
        h,
        ChannelOrder::Rgb,
        &SelectPolicy::Ball,
        Window::new(250, 170, 90, 80),
    )
    .unwrap();
    let before = ALLOCS.load(Ordering::SeqCst);
    for _ in 0..3 {
        let d = seg
            .detect_rgb(img.as_raw(), w, h, &SelectPolicy::Ball)
            .unwrap();
        assert!(d.selected.is_some());
        seg.moments_rgb(img.as_raw(), w, h).unwrap();
        seg.moments_bgr(img.as_raw(), w, h).unwrap();
        // Windowed detection (issue 11): inside a window, and a fall-back.
        let win = Window::new(250, 170, 90, 80);
        let d = seg
            .detect_window(
                img.as_raw(),
                w,
                h,
                ChannelOrder::Rgb,
                &SelectPolicy::Ball,
                win,
            )
            .unwrap();
        assert!(!d.fell_back);
        let far = Window::new(0, 0, 8, 8);
        let d = seg
            .detect_window(
                img.as_raw(),
                w,
                h,
                ChannelOrder::Rgb,
                &SelectPolicy::Ball,
                far,
            )
            .unwrap();
        assert!(d.fell_back);
    }
    assert_eq!(
        ALLOCS.load(Ordering::SeqCst) - before,
        0,
        "allocations in steady state"
    );
}
