//! The discrete-action network (paper Fig. 4): the conv trunk, FC 512, FC 256, and one Q value
//! per action (Left, Right, Forward); optionally with a dueling head (Wang et al. 2016), our
//! extension, off in every preset); and optionally a head that predicts the visit band each
//! action leads to (`dqn.band_prediction_weight`), our extension too, also off in every preset.

use burn::nn::{Linear, LinearConfig};
use burn::prelude::*;
use burn::tensor::activation::relu;

use mdrl_core::FRAME_WIDTH;

use super::conv_trunk::{ConvTrunk, ConvTrunkConfig, TRUNK_FEATURES};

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
}

impl DqnNetConfig {
    /// A network with freshly initialised weights on `device`.
    pub fn init(&self, device: &Device) -> DqnNet {
        DqnNet {
            trunk: ConvTrunkConfig::new(self.stack_frames).init(device),
            fc1: LinearConfig::new(TRUNK_FEATURES, 512).init(device),
            fc2: LinearConfig::new(512, 256).init(device),
            out: LinearConfig::new(256, self.actions).init(device),
            value: self.dueling.then(|| LinearConfig::new(256, 1).init(device)),
            band: self
                .band_head
                .then(|| LinearConfig::new(256, self.actions * FRAME_WIDTH).init(device)),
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

    /// The FC 256 features the head reads: `[batch, n, 60, 80]` to `[batch, 256]`.
    fn features(&self, state: Tensor<4>) -> Tensor<2> {
        let x = self.trunk.forward(state); // [batch, 1536]
        let x = relu(self.fc1.forward(x)); // [batch, 512]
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
}
