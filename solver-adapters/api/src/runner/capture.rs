//! Bounded capture of a child's output stream: copied into a file up to a byte cap (the rest
//! is drained and counted, so the child never blocks on a full pipe), last lines kept in memory.

use std::collections::VecDeque;
use std::path::Path;
use tokio::io::{AsyncRead, AsyncReadExt, AsyncWriteExt};

/// Bytes of one stream written to its file; beyond this the stream is drained unrecorded.
pub const CAPTURE_CAP_BYTES: u64 = 64 << 20;
/// Lines of each stream kept for error messages.
pub const TAIL_LINES: usize = 40;
const TAIL_LINE_CHARS: usize = 400;

/// Keeps the last `max` lines of a byte stream (lossy UTF-8, long lines clipped).
#[derive(Debug)]
pub struct TailBuffer {
    max: usize,
    lines: VecDeque<String>,
    partial: Vec<u8>,
}

impl TailBuffer {
    pub fn new(max: usize) -> Self {
        TailBuffer { max, lines: VecDeque::new(), partial: Vec::new() }
    }

    pub fn push(&mut self, bytes: &[u8]) {
        for &b in bytes {
            if b == b'\n' {
                let line = std::mem::take(&mut self.partial);
                self.push_line(&line);
            } else if self.partial.len() < TAIL_LINE_CHARS * 4 {
                self.partial.push(b);
            }
        }
    }

    fn push_line(&mut self, raw: &[u8]) {
        let mut s = String::from_utf8_lossy(raw).trim_end_matches('\r').to_string();
        if s.chars().count() > TAIL_LINE_CHARS {
            s = s.chars().take(TAIL_LINE_CHARS).collect::<String>() + "…";
        }
        if self.lines.len() == self.max {
            self.lines.pop_front();
        }
        if self.max > 0 {
            self.lines.push_back(s);
        }
    }

    pub fn finish(mut self) -> Vec<String> {
        if !self.partial.is_empty() {
            let line = std::mem::take(&mut self.partial);
            self.push_line(&line);
        }
        self.lines.into_iter().collect()
    }
}

/// Copy `stream` into `file` (truncated first) up to `cap` bytes; return the tail lines.
pub async fn capture<R: AsyncRead + Unpin>(mut stream: R, file: &Path, cap: u64) -> std::io::Result<Vec<String>> {
    // Without a file the stream is still drained (a child must never block on a full pipe).
    let (mut out, open_error) = match tokio::fs::File::create(file).await {
        Ok(f) => (Some(f), None),
        Err(e) => (None, Some(e)),
    };
    let mut tail = TailBuffer::new(TAIL_LINES);
    let mut written: u64 = 0;
    let mut dropped: u64 = 0;
    let mut buf = vec![0u8; 16 * 1024];
    loop {
        let n = stream.read(&mut buf).await?;
        if n == 0 {
            break;
        }
        let chunk = &buf[..n];
        tail.push(chunk);
        let room = cap.saturating_sub(written) as usize;
        let keep = room.min(n);
        if let (Some(f), true) = (out.as_mut(), keep > 0) {
            f.write_all(&chunk[..keep]).await?;
            written += keep as u64;
        }
        dropped += (n - keep) as u64;
    }
    if let Some(e) = open_error {
        return Err(e);
    }
    let Some(mut out) = out else { return Ok(tail.finish()) };
    if dropped > 0 {
        let note = format!("\n[twinmorph: output truncated, {dropped} further bytes not recorded]\n");
        out.write_all(note.as_bytes()).await?;
    }
    out.flush().await?;
    Ok(tail.finish())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tail_keeps_last_lines_across_chunks() {
        let mut t = TailBuffer::new(2);
        t.push(b"one\ntw");
        t.push(b"o\nthree\nfour");
        assert_eq!(t.finish(), vec!["three".to_string(), "four".to_string()]);
    }

    #[tokio::test]
    async fn capture_is_bounded_but_drains_everything() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("out.txt");
        let data: Vec<u8> = (0..1000).flat_map(|i| format!("line {i}\n").into_bytes()).collect();
        let tail = capture(&data[..], &path, 100).await.unwrap();
        let text = std::fs::read_to_string(&path).unwrap();
        assert!(text.starts_with("line 0\nline 1\n"));
        assert!(text.contains("output truncated"));
        assert!(text.len() < 200);
        assert_eq!(tail.last().map(String::as_str), Some("line 999"));
        assert_eq!(tail.len(), TAIL_LINES);
    }
}
