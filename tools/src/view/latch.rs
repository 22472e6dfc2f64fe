//! What the view keeps for clients that subscribe late: the last message of
//! every channel that is sent only once an episode (the map, the structure, the
//! truth), and of the bodies, sent to a client when it subscribes.

use foxglove::websocket::{ChannelView, Client, ServerListener};
use foxglove::{ChannelId, RawChannel};
use std::collections::HashMap;
use std::sync::{Arc, Mutex};

/// A channel and its last message.
type Kept = (Arc<RawChannel>, Arc<[u8]>);

#[derive(Debug, Default)]
pub(super) struct Latch {
    last: Mutex<HashMap<ChannelId, Kept>>,
}

impl Latch {
    /// Keeps `data` as the last message of `channel`.
    pub(super) fn keep(&self, channel: &Arc<RawChannel>, data: &[u8]) {
        if let Ok(mut last) = self.last.lock() {
            last.insert(channel.id(), (channel.clone(), data.into()));
        }
    }
}

impl ServerListener for Latch {
    fn on_subscribe(&self, client: Client, channel: ChannelView) {
        let kept = self
            .last
            .lock()
            .ok()
            .and_then(|last| last.get(&channel.id()).cloned());
        if let Some((raw, data)) = kept {
            raw.log_to_sink(&data, client.sink_id());
        }
    }
}
