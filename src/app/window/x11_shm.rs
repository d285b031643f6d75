//! Presents CPU-side frames to an X11 window through MIT-SHM shared memory.
//!
//! Why: on a software rasteriser (lavapipe) without DRI3 (Xvfb, remote-less servers without a
//! GPU), Mesa's Vulkan WSI sends every frame through the X socket as a `PutImage` request (its
//! MIT-SHM path needs DRI3). At 1280x720 that is 3.7 MB a frame, written in pieces while the
//! server drains them; the next frame's round trips then wait for the server to finish. Here
//! the frame is written once into a shared segment and the server copies it from there
//! (`ShmPutImage`); two segments alternate, so the server copies one while the next frame is
//! drawn.

use std::ptr::NonNull;

use x11rb::connection::Connection;
use x11rb::protocol::Event;
use x11rb::protocol::shm::ConnectionExt as _;
use x11rb::protocol::xproto::{self, ConnectionExt as _};
use x11rb::rust_connection::RustConnection;

/// Why MIT-SHM presentation is not available (the caller falls back to the Vulkan swapchain).
#[derive(Debug, thiserror::Error)]
pub enum ShmError {
    /// No X display, or the connection failed.
    #[error("X11 connection: {0}")]
    Connect(String),
    /// The server lacks MIT-SHM, or is remote (shared memory does not reach it).
    #[error("MIT-SHM unavailable: {0}")]
    NoShm(String),
    /// The window's pixel format is not 32-bit BGRX/BGRA little-endian.
    #[error("unsupported window pixel format: {0}")]
    Format(String),
    /// A request failed.
    #[error("X11 request: {0}")]
    Request(String),
}

fn request_error(e: impl std::fmt::Display) -> ShmError {
    ShmError::Request(e.to_string())
}

/// One System V shared-memory segment attached to the X server.
struct Segment {
    seg: u32,
    addr: NonNull<u8>,
    len: usize,
    /// A `ShmPutImage` from this segment the server has not completed yet.
    in_flight: bool,
}

impl Segment {
    fn new(conn: &RustConnection, len: usize) -> Result<Self, ShmError> {
        // SAFETY: plain System V calls; the segment is private to this process and the server,
        // marked for removal as soon as both have attached (IPC_RMID), detached in `free`.
        unsafe {
            let id = libc::shmget(libc::IPC_PRIVATE, len, libc::IPC_CREAT | 0o600);
            if id < 0 {
                return Err(ShmError::NoShm(format!(
                    "shmget of {len} bytes: {}",
                    std::io::Error::last_os_error()
                )));
            }
            let addr = libc::shmat(id, std::ptr::null(), 0);
            if addr as isize == -1 {
                let e = std::io::Error::last_os_error();
                libc::shmctl(id, libc::IPC_RMID, std::ptr::null_mut());
                return Err(ShmError::NoShm(format!("shmat: {e}")));
            }
            let attach = conn.generate_id().map_err(request_error).and_then(|seg| {
                conn.shm_attach(seg, id as u32, true)
                    .map_err(request_error)?
                    .check()
                    .map_err(|e| ShmError::NoShm(format!("the server cannot attach: {e}")))?;
                Ok(seg)
            });
            libc::shmctl(id, libc::IPC_RMID, std::ptr::null_mut());
            match (attach, NonNull::new(addr.cast::<u8>())) {
                (Ok(seg), Some(addr)) => Ok(Self {
                    seg,
                    addr,
                    len,
                    in_flight: false,
                }),
                (Err(e), _) => {
                    libc::shmdt(addr);
                    Err(e)
                }
                (Ok(_), None) => Err(ShmError::NoShm("shmat returned null".into())),
            }
        }
    }

    fn bytes_mut(&mut self) -> &mut [u8] {
        // SAFETY: `addr` maps `len` bytes for the segment's lifetime; the server only reads it
        // (attached read-only) and `in_flight` keeps us from writing while it does.
        unsafe { std::slice::from_raw_parts_mut(self.addr.as_ptr(), self.len) }
    }

    fn free(self, conn: &RustConnection) {
        let _ = conn.shm_detach(self.seg);
        let _ = conn.flush();
        // SAFETY: `addr` came from shmat and is not used after this.
        unsafe {
            libc::shmdt(self.addr.as_ptr().cast());
        }
    }
}

/// A connection to `$DISPLAY` on which frames can be presented through MIT-SHM (checked at its
/// root window), for [`ShmPresenter::new`]. Keep it open until the window has its own: an X
/// server without other clients resets when the last one leaves (Xvfb), and a connection
/// attempt during the reset fails.
pub fn probe() -> Result<RustConnection, ShmError> {
    let (conn, screen) = x11rb::connect(None).map_err(|e| ShmError::Connect(e.to_string()))?;
    let root = conn
        .setup()
        .roots
        .get(screen)
        .map(|s| s.root)
        .ok_or_else(|| ShmError::Connect(format!("no screen {screen}")))?;
    check_window(&conn, root)?;
    // A small segment proves that shared memory reaches the server (it does not when the server
    // is remote or in another IPC namespace).
    Segment::new(&conn, 4096)?.free(&conn);
    Ok(conn)
}

/// Checks that `conn`'s server has MIT-SHM and that `window` takes 32-bit little-endian BGRX
/// pixels; returns its depth.
fn check_window(conn: &RustConnection, window: u32) -> Result<u8, ShmError> {
    conn.shm_query_version()
        .map_err(|e| ShmError::NoShm(e.to_string()))?
        .reply()
        .map_err(|e| ShmError::NoShm(e.to_string()))?;
    let geometry = conn
        .get_geometry(window)
        .map_err(request_error)?
        .reply()
        .map_err(request_error)?;
    let depth = geometry.depth;
    let setup = conn.setup();
    let bpp = setup
        .pixmap_formats
        .iter()
        .find(|f| f.depth == depth)
        .map(|f| f.bits_per_pixel);
    if bpp != Some(32) || !matches!(depth, 24 | 32) {
        return Err(ShmError::Format(format!(
            "depth {depth}, {bpp:?} bits per pixel (need depth 24 or 32 at 32 bits)"
        )));
    }
    if setup.image_byte_order != xproto::ImageOrder::LSB_FIRST {
        return Err(ShmError::Format("big-endian image byte order".into()));
    }
    let attributes = conn
        .get_window_attributes(window)
        .map_err(request_error)?
        .reply()
        .map_err(request_error)?;
    let red_mask = setup
        .roots
        .iter()
        .flat_map(|s| s.allowed_depths.iter())
        .flat_map(|d| d.visuals.iter())
        .find(|v| v.visual_id == attributes.visual)
        .map(|v| v.red_mask);
    if red_mask != Some(0x00ff_0000) {
        return Err(ShmError::Format(format!(
            "visual red mask {red_mask:x?} (need 0xff0000: BGRX in memory)"
        )));
    }
    Ok(depth)
}

/// Presents BGRX frames to one window.
pub struct ShmPresenter {
    conn: RustConnection,
    window: u32,
    gc: u32,
    depth: u8,
    segments: Vec<Segment>,
    next: usize,
    size: (u32, u32),
}

/// Segments in rotation: the server copies one while the next frame is written into the other.
const SEGMENTS: usize = 2;

impl ShmPresenter {
    /// Presents to `window` over `conn` (a connection of its own, beside winit's) after checking
    /// that it can be drawn through MIT-SHM with 32-bit little-endian BGRX pixels.
    pub fn new(conn: RustConnection, window: u32) -> Result<Self, ShmError> {
        let depth = check_window(&conn, window)?;
        let gc = conn.generate_id().map_err(request_error)?;
        conn.create_gc(
            gc,
            window,
            &xproto::CreateGCAux::new().graphics_exposures(0),
        )
        .map_err(request_error)?
        .check()
        .map_err(request_error)?;
        Ok(Self {
            conn,
            window,
            gc,
            depth,
            segments: Vec::new(),
            next: 0,
            size: (0, 0),
        })
    }

    fn release(&mut self) {
        self.wait_all();
        for s in self.segments.drain(..) {
            s.free(&self.conn);
        }
        let _ = self.conn.free_gc(self.gc);
        let _ = self.conn.flush();
    }

    fn resize(&mut self, width: u32, height: u32) -> Result<(), ShmError> {
        self.wait_all();
        for s in self.segments.drain(..) {
            s.free(&self.conn);
        }
        let len = width as usize * height as usize * 4;
        for _ in 0..SEGMENTS {
            self.segments.push(Segment::new(&self.conn, len.max(4))?);
        }
        self.size = (width, height);
        self.next = 0;
        Ok(())
    }

    /// Reads the server's events up to the completion of every put in flight.
    fn wait_all(&mut self) {
        while self.segments.iter().any(|s| s.in_flight) {
            if !self.wait_event() {
                break;
            }
        }
    }

    /// Waits for one event; `false` when the connection is gone.
    fn wait_event(&mut self) -> bool {
        match self.conn.wait_for_event() {
            Ok(event) => {
                self.note(event);
                true
            }
            Err(_) => {
                for s in &mut self.segments {
                    s.in_flight = false;
                }
                false
            }
        }
    }

    fn note(&mut self, event: Event) {
        match event {
            Event::ShmCompletion(done) => {
                for s in &mut self.segments {
                    if s.seg == done.shmseg {
                        s.in_flight = false;
                    }
                }
            }
            // A put that failed (the window went away) completes with an error instead; this
            // connection sends nothing else.
            Event::Error(_) => {
                for s in &mut self.segments {
                    s.in_flight = false;
                }
            }
            _ => {}
        }
    }

    /// Presents a `width` x `height` frame: `fill` writes its rows (BGRX, `width * 4` bytes a
    /// row, top to bottom) into the shared buffer, then the server copies it into the window.
    pub fn present(
        &mut self,
        width: u32,
        height: u32,
        fill: impl FnOnce(&mut [u8]),
    ) -> Result<(), ShmError> {
        if width == 0 || height == 0 || width > u32::from(u16::MAX) || height > u32::from(u16::MAX)
        {
            return Ok(());
        }
        if self.size != (width, height) {
            self.resize(width, height)?;
        }
        while let Ok(Some(event)) = self.conn.poll_for_event() {
            self.note(event);
        }
        let i = self.next;
        while self.segments[i].in_flight {
            if !self.wait_event() {
                break;
            }
        }
        let segment = &mut self.segments[i];
        fill(segment.bytes_mut());
        let (w, h) = (width as u16, height as u16);
        self.conn
            .shm_put_image(
                self.window,
                self.gc,
                w,
                h,
                0,
                0,
                w,
                h,
                0,
                0,
                self.depth,
                xproto::ImageFormat::Z_PIXMAP.into(),
                true,
                segment.seg,
                0,
            )
            .map_err(request_error)?;
        segment.in_flight = true;
        self.conn.flush().map_err(request_error)?;
        self.next = (i + 1) % self.segments.len();
        Ok(())
    }
}

impl Drop for ShmPresenter {
    fn drop(&mut self) {
        self.release();
    }
}
