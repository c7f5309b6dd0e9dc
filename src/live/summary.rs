//! What the live view did, for the run's summary line.

/// One client's deliveries.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ClientReport {
    /// The client's address.
    pub addr: std::net::SocketAddr,
    /// Messages of its subscriptions the server had for it.
    pub offered: u64,
    /// Messages written to its connection.
    pub written: u64,
}

impl ClientReport {
    /// Messages it lost: its queue was full (it read too slowly), or it left or was cut off
    /// with messages still queued.
    pub fn lost(&self) -> u64 {
        self.offered.saturating_sub(self.written)
    }
}

/// The live view's account of a run.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct LiveSummary {
    /// Where it listened.
    pub addr: std::net::SocketAddr,
    /// Cycle records the server took from the loop.
    pub records: u64,
    /// Cycle records the loop's queue dropped (the server thread was behind).
    pub dropped: u64,
    /// Every client that connected, in order of arrival.
    pub clients: Vec<ClientReport>,
    /// The cycle at which a client's `stop` parameter ended the run, if one did.
    pub stop_latched: Option<u64>,
}

impl LiveSummary {
    /// Messages lost over all clients.
    pub fn lost(&self) -> u64 {
        self.clients.iter().map(ClientReport::lost).sum()
    }
}

impl std::fmt::Display for LiveSummary {
    /// `ws://127.0.0.1:8765: 2000 records, 0 dropped; 1 client, 0 lost (127.0.0.1:5000 got 8001 of 8001)`
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "ws://{}: {} records, {} dropped; {} client{}, {} lost",
            self.addr,
            self.records,
            self.dropped,
            self.clients.len(),
            if self.clients.len() == 1 { "" } else { "s" },
            self.lost()
        )?;
        let each: Vec<String> = self
            .clients
            .iter()
            .map(|c| format!("{} got {} of {}", c.addr, c.written, c.offered))
            .collect();
        if !each.is_empty() {
            write!(f, " ({})", each.join(", "))?;
        }
        if let Some(cycle) = self.stop_latched {
            write!(f, "; stop latched at cycle {cycle}")?;
        }
        Ok(())
    }
}
