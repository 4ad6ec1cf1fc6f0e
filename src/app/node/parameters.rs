//! Applying a parameter set to the running node. The parameter store has checked every value
//! before it changed (a refused set changes nothing); what changed is applied here.

use log::{info, warn};

use super::inputs::{demo_frames, ClipPlayer};
use super::transport::{Outlet, Transport};
use super::Node;
use crate::app::params;
use crate::skeleton::demo::HulaDancer;

impl<T: Transport, O: Outlet> Node<T, O> {
    /// Applies the parameters changed since the last turn.
    pub(super) fn apply_parameter_changes(&mut self) {
        let changed = self.transport.poll_parameters();
        if changed.is_empty() {
            return;
        }
        if changed.iter().any(|n| n == "cloth.material") {
            self.apply_material();
        }
        let before = self.config.skeleton.clone();
        self.apply_parameters(&changed);
        if self.config.skeleton != before {
            self.inputs.player = ClipPlayer::new(&self.config).unwrap_or_else(|e| {
                warn!("{e}");
                None
            });
        }
    }

    /// `cloth.material` sets `cloth.*` from the fabric (applied with the next poll).
    fn apply_material(&mut self) {
        let values = self.transport.parameters();
        let material = values
            .str("cloth.material")
            .unwrap_or(params::CUSTOM_MATERIAL)
            .to_string();
        match params::material_values(values, &material)
            .and_then(|v| self.transport.set_parameters(v))
        {
            Ok(()) => info!("cloth.material {material}: cloth.* set from the fabric"),
            Err(e) => warn!("cloth.material {material} not applied: {e}"),
        }
    }

    /// Applies changed parameters (already checked by the store's validator).
    fn apply_parameters(&mut self, changed: &[String]) {
        let fresh = match params::node_config(self.transport.parameters()) {
            Ok(c) => c,
            Err(e) => {
                // The validator accepted these values; a failure here means a file changed
                // under us (body.file). Keep what runs.
                warn!("parameters not applied: {e}");
                return;
            }
        };
        match self.driver.set_config(fresh.driver.clone()) {
            Ok(true) => info!("cloth rebuilt ({})", changed.join(", ")),
            Ok(false) => {}
            Err(e) => {
                warn!("parameters not applied: {e}");
                return;
            }
        }
        let (config, inputs, out) = (&self.config, &mut self.inputs, &mut self.out);
        if fresh.skeleton.fixed_frame != config.skeleton.fixed_frame {
            out.builder.set_frame_id(&fresh.skeleton.fixed_frame);
        }
        inputs
            .tf
            .set_loop_backward(fresh.driver.filter.loop_backward_s);
        if fresh.skeleton.naming != config.skeleton.naming
            || fresh.skeleton.fixed_frame != config.skeleton.fixed_frame
        {
            inputs
                .tf
                .set_naming(fresh.skeleton.naming.clone(), &fresh.skeleton.fixed_frame);
        }
        if fresh.skeleton.source != config.skeleton.source {
            info!(
                "skeleton source {} -> {}",
                config.skeleton.source.name(),
                fresh.skeleton.source.name()
            );
            inputs.tf.restart();
        }
        if fresh.demo.dancer != config.demo.dancer {
            if let Ok(d) = HulaDancer::new(fresh.demo.dancer.clone()) {
                inputs.demo.dancer = d;
            }
        }
        if fresh.texture != config.texture {
            match fresh.texture.load() {
                Ok(t) => out.builder.set_texture(t),
                // The validator decoded it a moment ago: the file changed under us. Keep the print.
                Err(e) => warn!("{e}"),
            }
        }
        inputs.demo.frame_names = demo_frames(&fresh, self.resolver.namespace());
        info!("parameters set: {}", changed.join(", "));
        self.config = fresh;
    }
}
