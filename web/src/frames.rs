//! The fused 80×60 depth frame and the short-term memory stack, as images. A byte is depth
//! (`255 · d / 5 m`, SPEC section 3); near is drawn bright, far dark, and 0 (no reading: under
//! the camera's 0.5 m, or a dropout) is drawn in a dark blue, so the IR bands that fusion writes
//! into the frame stand out.

use mdrl_core::{FRAME_HEIGHT, FRAME_WIDTH, Frame, FrameStack};
use wasm_bindgen::{Clamped, JsValue};
use web_sys::{CanvasRenderingContext2d, ImageData};

/// The RGBA pixels of `frame` scaled by `scale` (nearest neighbour).
pub fn rgba(frame: &Frame, scale: usize) -> Vec<u8> {
    let (w, h) = (FRAME_WIDTH * scale, FRAME_HEIGHT * scale);
    let mut pixels = vec![0; w * h * 4];
    for y in 0..h {
        for x in 0..w {
            let byte = frame.get(y / scale, x / scale);
            let colour = if byte == 0 {
                [24, 32, 64]
            } else {
                let v = 255 - byte;
                [v, v, v]
            };
            let at = (y * w + x) * 4;
            pixels[at..at + 3].copy_from_slice(&colour);
            pixels[at + 3] = 255;
        }
    }
    pixels
}

/// Draws `frame` with its top-left corner at (`x`, `y`), `scale` canvas pixels per pixel.
pub fn draw_frame(
    ctx: &CanvasRenderingContext2d,
    frame: &Frame,
    x: f64,
    y: f64,
    scale: f64,
) -> Result<(), JsValue> {
    let scale = scale.round().max(1.0) as usize;
    let pixels = rgba(frame, scale);
    let image = ImageData::new_with_u8_clamped_array_and_sh(
        Clamped(&pixels),
        (FRAME_WIDTH * scale) as u32,
        (FRAME_HEIGHT * scale) as u32,
    )?;
    ctx.put_image_data(&image, x, y)
}

/// Draws the n frames of `stack` in a row, newest on the left, 4 pixels apart.
pub fn draw_stack(
    ctx: &CanvasRenderingContext2d,
    stack: &FrameStack,
    scale: f64,
) -> Result<(), JsValue> {
    let width = FRAME_WIDTH as f64 * scale.round().max(1.0) + 4.0;
    for (i, frame) in stack.newest_first().enumerate() {
        draw_frame(ctx, frame, i as f64 * width, 0.0, scale)?;
    }
    Ok(())
}
