//! Storage the output loop writes into, touched when it is made: a first write to a fresh
//! page faults inside the loop, and a fault can wait for the process's memory-map lock while
//! another thread maps or unmaps a large buffer (tract's tensors, a growing feature buffer).

/// An empty vector with room for `capacity` values whose memory is already resident.
pub fn resident_vec<T: Copy + Default>(capacity: usize) -> Vec<T> {
    let mut v = Vec::with_capacity(capacity);
    v.resize(capacity, T::default());
    // Keep the writes: they are what makes the pages resident.
    std::hint::black_box(&mut v);
    v.clear();
    v
}

#[cfg(test)]
mod tests {
    #[test]
    fn is_empty_with_the_room_asked_for() {
        let v = super::resident_vec::<f32>(10_000);
        assert!(v.is_empty() && v.capacity() >= 10_000);
    }
}
