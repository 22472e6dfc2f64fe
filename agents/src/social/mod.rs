//! The social layer, pure: the organization's rules (who may say what to whom, how
//! far), motivation, the ordered inbox of lockstep, heartbeats and the election of
//! the leader, the contract net, the arbitration function, and the encoding of
//! taught plans. The agents' processes wire these to `collab` and
//! `collab/experience`.

pub mod arbitration;
pub mod contract_net;
pub mod inbox;
pub mod liveness;
pub mod motivation;
pub mod rules;
pub mod teaching;
