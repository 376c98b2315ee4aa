//! The discrete-action network (paper Fig. 4): the conv trunk, FC 512, FC 256, and one Q value
//! per action (Left, Right, Forward); optionally with a dueling head (Wang et al. 2016), our
//! extension, off in every preset); and optionally a head that predicts the visit band each
//! action leads to (`dqn.band_prediction_weight`), our extension too, also off in every preset;
//! and optionally recurrent (`dqn.recurrent`, DRQN): the layers up to FC 256 read each frame
//! alone and a GRU folds their features over the state's frames, also off in every preset.

use burn::nn::{Linear, LinearConfig};
use burn::prelude::*;
use burn::tensor::activation::relu;

use mdrl_core::FRAME_WIDTH;

use super::conv_trunk::{ConvTrunk, ConvTrunkConfig, TRUNK_FEATURES};
use super::frame_gru::{FrameGru, FrameGruConfig};

/// Features the Q head reads: FC 256's outputs, or the GRU's hidden state of the same size.
const FEATURES: usize = 256;

/// Configuration of a [`DqnNet`].
#[derive(Config, Debug)]
pub struct DqnNetConfig {
    /// n, the frames stacked in a state (1 to 16; the paper's choice is 8).
    pub stack_frames: usize,
    /// Actions, one Q output each.
    #[config(default = 3)]
    pub actions: usize,
    /// A dueling head: Q(s, a) = V(s) + A(s, a) − mean_a′ A(s, a′), V and A both from the FC 256
    /// features (`dqn.dueling`). Off: the paper's one linear layer to the Q values.
    #[config(default = false)]
    pub dueling: bool,
    /// A band-prediction head: for each action, the visit band (one value per image column) of
    /// the frame it leads to, from the FC 256 features (`dqn.band_prediction_weight`). Off: the
    /// paper's network. It takes no part in Q; the loss it adds shapes the shared features.
    #[config(default = false)]
    pub band_head: bool,
    /// Recurrent (`dqn.recurrent`; DRQN, Hausknecht and Stone 2015): the trunk, FC 512 and
    /// FC 256 read each of the n frames alone (one input channel), and a GRU of 256 folds
    /// their features from the oldest frame to the newest; the heads read its last state.
    /// Off: the paper's network, whose first convolution reads the n frames as channels.
    #[config(default = false)]
    pub recurrent: bool,
}

/// Q(s, ·) for a stacked state.
#[derive(Module, Debug)]
pub struct DqnNet {
    trunk: ConvTrunk,
    fc1: Linear,
    fc2: Linear,
    /// The Q values, or with a dueling head the advantages A(s, ·).
    out: Linear,
    /// The dueling head's state value V(s); none in the paper's network.
    value: Option<Linear>,
    /// The band-prediction head, `actions × FRAME_WIDTH` outputs; none in the paper's network.
    band: Option<Linear>,
    /// The GRU over the frames' features of a recurrent network; none in the paper's network.
    memory: Option<FrameGru>,
}

impl DqnNetConfig {
    /// A network with freshly initialised weights on `device`.
    pub fn init(&self, device: &Device) -> DqnNet {
        DqnNet {
            // A recurrent network's trunk reads one frame at a time.
            trunk: ConvTrunkConfig::new(if self.recurrent { 1 } else { self.stack_frames })
                .init(device),
            fc1: LinearConfig::new(TRUNK_FEATURES, 512).init(device),
            fc2: LinearConfig::new(512, FEATURES).init(device),
            out: LinearConfig::new(FEATURES, self.actions).init(device),
            value: self
                .dueling
                .then(|| LinearConfig::new(FEATURES, 1).init(device)),
            band: self
                .band_head
                .then(|| LinearConfig::new(FEATURES, self.actions * FRAME_WIDTH).init(device)),
            memory: self
                .recurrent
                .then(|| FrameGruConfig::new(FEATURES, FEATURES).init(device)),
        }
    }
}

impl DqnNet {
    /// # Shapes
    /// - state: `[batch, n, 60, 80]`
    /// - output: `[batch, actions]`, Q values, no activation
    pub fn forward(&self, state: Tensor<4>) -> Tensor<2> {
        self.q_head(self.features(state))
    }

    /// Q values and, where the network has the band head, its predictions, from one pass of
    /// the trunk.
    ///
    /// # Shapes
    /// - state: `[batch, n, 60, 80]`
    /// - output: `[batch, actions]` Q values, and `[batch, actions, 80]` predicted bands (the
    ///   share of the floor ahead along each image column that is new, 0 to 1, as the band's
    ///   pixels are once scaled)
    pub fn forward_with_band(&self, state: Tensor<4>) -> (Tensor<2>, Option<Tensor<3>>) {
        let x = self.features(state); // [batch, 256]
        let band = self.band.as_ref().map(|band| {
            let [batch, _] = x.dims();
            band.forward(x.clone())
                .reshape([batch, self.actions(), FRAME_WIDTH])
        });
        (self.q_head(x), band)
    }

    /// Q values from the FC 256 features.
    fn q_head(&self, x: Tensor<2>) -> Tensor<2> {
        let out = self.out.forward(x.clone()); // [batch, actions]
        match &self.value {
            None => out,
            // The advantages' mean is taken out so that V and A are identifiable (Wang et al.
            // 2016, eq. 9).
            Some(value) => value.forward(x) + out.clone() - out.mean_dim(1), // [batch, actions]
        }
    }

    /// Actions, one Q output each.
    fn actions(&self) -> usize {
        self.out.weight.val().dims()[1]
    }

    /// The features the heads read, `[batch, n, 60, 80]` to `[batch, 256]`: FC 256's, or in a
    /// recurrent network the GRU's last state over each frame's FC 256 features.
    fn features(&self, state: Tensor<4>) -> Tensor<2> {
        match &self.memory {
            None => self.frame_features(state),
            Some(memory) => {
                let [batch, n, height, width] = state.dims();
                let each = self.frame_features(state.reshape([batch * n, 1, height, width]));
                memory.forward(each.reshape([batch, n, FEATURES]))
            }
        }
    }

    /// The trunk, FC 512 and FC 256: `[rows, channels, 60, 80]` to `[rows, 256]`.
    fn frame_features(&self, input: Tensor<4>) -> Tensor<2> {
        let x = self.trunk.forward(input); // [rows, 1536]
        let x = relu(self.fc1.forward(x)); // [rows, 512]
        relu(self.fc2.forward(x))
    }

    /// Whether the network has a dueling head.
    pub fn is_dueling(&self) -> bool {
        self.value.is_some()
    }

    /// Whether the network has the band-prediction head.
    pub fn predicts_band(&self) -> bool {
        self.band.is_some()
    }

    /// Whether the network is recurrent over the state's frames.
    pub fn is_recurrent(&self) -> bool {
        self.memory.is_some()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cpu_device;

    fn state(batch: usize) -> Tensor<4> {
        let values: Vec<f32> = (0..batch * 60 * 80)
            .map(|i| ((i * 7919) % 1000) as f32 / 1000.0)
            .collect();
        Tensor::<1>::from_floats(values.as_slice(), &cpu_device()).reshape([batch, 1, 60, 80])
    }

    fn values<const D: usize>(tensor: Tensor<D>) -> Vec<f32> {
        tensor.into_data().try_to_vec::<f32>().unwrap()
    }

    #[test]
    fn the_dueling_head_is_the_value_plus_the_advantages_less_their_mean() {
        let net = DqnNetConfig::new(1).with_dueling(true).init(&cpu_device());
        assert!(net.is_dueling());
        let features = net.features(state(2));
        let a = values(net.out.forward(features.clone())); // [2, 3]
        let v = values(net.value.as_ref().unwrap().forward(features)); // [2, 1]
        let q = values(net.forward(state(2)));
        assert_eq!(q.len(), 6);
        for row in 0..2 {
            let mean_a = a[row * 3..row * 3 + 3].iter().sum::<f32>() / 3.0;
            for action in 0..3 {
                let expected = v[row] + a[row * 3 + action] - mean_a;
                let got = q[row * 3 + action];
                assert!((got - expected).abs() < 1e-5, "{got} against {expected}");
            }
            // So Q's mean over the actions is V.
            let mean_q = q[row * 3..row * 3 + 3].iter().sum::<f32>() / 3.0;
            assert!((mean_q - v[row]).abs() < 1e-5);
        }
    }

    #[test]
    fn the_papers_network_has_no_value_head() {
        let net = DqnNetConfig::new(1).init(&cpu_device());
        assert!(!net.is_dueling());
        assert!(!net.predicts_band());
        assert_eq!(net.forward(state(1)).dims(), [1, 3]);
        assert!(net.forward_with_band(state(1)).1.is_none());
    }

    #[test]
    fn the_band_head_reads_the_features_q_reads_and_leaves_q_as_it_is() {
        let net = DqnNetConfig::new(1)
            .with_band_head(true)
            .init(&cpu_device());
        assert!(net.predicts_band());
        let (q, band) = net.forward_with_band(state(2));
        assert_eq!(values(q), values(net.forward(state(2))));
        let band = band.expect("a band head");
        assert_eq!(band.dims(), [2, 3, FRAME_WIDTH]);
        // Row-major [batch, action, column]: the head's flat outputs, action by action.
        let flat = values(net.band.as_ref().unwrap().forward(net.features(state(2))));
        assert_eq!(values(band), flat);
    }

    #[test]
    fn a_recurrent_network_reads_each_frame_alone_and_folds_them_with_its_gru() {
        let device = cpu_device();
        let net = DqnNetConfig::new(3).with_recurrent(true).init(&device);
        assert!(net.is_recurrent());
        let frames = state(6).reshape([2, 3, 60, 80]);
        let q = values(net.forward(frames.clone()));
        assert_eq!(q.len(), 6);

        // By hand: each frame through the one-channel layers on its own, then the GRU over
        // the three per sample.
        let mut each = Vec::new();
        for row in 0..2 {
            for frame in 0..3 {
                let one = frames.clone().narrow(0, row, 1).narrow(1, frame, 1);
                each.extend(values(net.frame_features(one)));
            }
        }
        let each = Tensor::<1>::from_floats(each.as_slice(), &device).reshape([2, 3, FEATURES]);
        let h = net.memory.as_ref().unwrap().forward(each);
        let expected = values(net.q_head(h));
        for (got, expected) in q.iter().zip(&expected) {
            assert!((got - expected).abs() < 1e-5, "{got} against {expected}");
        }

        // The newest frame and the oldest swapped: the same frames, another Q.
        let swapped = Tensor::cat(
            vec![
                frames.clone().narrow(1, 2, 1),
                frames.clone().narrow(1, 1, 1),
                frames.narrow(1, 0, 1),
            ],
            1,
        );
        assert_ne!(values(net.forward(swapped)), q);
    }
}
