//! A typed client of a running cell: what the runner, `glint cell grasp` and the tests use.

use std::time::Duration;

use glint_shared::BusError;
use glint_shared::bus::{self, request};
use glint_shared::config::CellConfig;
use glint_shared::keys::Keys;
use glint_shared::msg::{
    ArmPlan, ExecuteRequest, Grasp, GraspOutcome, Header, ObjectSelection, PlanRequest, ResetRequest, SCHEMA_VERSION,
    SceneRequest, SceneState,
};

/// A Zenoh client session plus the cell's keys.
#[derive(Debug, Clone)]
pub struct CellClient {
    pub session: zenoh::Session,
    pub keys: Keys,
    pub timeout: Duration,
    /// Random-crop parameters sent with each proposal (`None`: perception's, the paper's).
    pub crop: Option<glint_shared::msg::CropPolicy>,
    seq: u64,
}

impl CellClient {
    /// Connects to the cell's router, waiting up to `connect_wait` for it.
    pub async fn connect(cfg: &CellConfig, connect_wait: Duration) -> Result<Self, BusError> {
        let session = bus::open_client(&cfg.zenoh, connect_wait).await?;
        Ok(Self::with_session(session, cfg))
    }

    pub fn with_session(session: zenoh::Session, cfg: &CellConfig) -> Self {
        Self {
            session,
            keys: Keys::new(&cfg.cell.id),
            timeout: Duration::from_millis(cfg.zenoh.query_timeout_ms),
            crop: None,
            seq: 0,
        }
    }

    fn header(&mut self) -> Header {
        self.seq += 1;
        Header::new(self.seq, "world")
    }

    pub async fn reset(&mut self, seed: u64, objects: ObjectSelection) -> Result<SceneState, BusError> {
        let req = ResetRequest { schema: SCHEMA_VERSION, header: self.header(), seed, objects };
        request(&self.session, &self.keys.reset(), &req, self.timeout).await
    }

    pub async fn scene(&mut self) -> Result<SceneState, BusError> {
        let req = SceneRequest { schema: SCHEMA_VERSION, header: self.header() };
        request(&self.session, &self.keys.scene_query(), &req, self.timeout).await
    }

    pub async fn plan(&mut self, grasp: Grasp, start_rad: Option<[f64; 7]>) -> Result<ArmPlan, BusError> {
        let req = PlanRequest { schema: SCHEMA_VERSION, header: self.header(), grasp, start_rad };
        request(&self.session, &self.keys.plan(), &req, self.timeout).await
    }

    pub async fn execute(&mut self, plan: ArmPlan) -> Result<GraspOutcome, BusError> {
        let req = ExecuteRequest { schema: SCHEMA_VERSION, header: self.header(), plan };
        request(&self.session, &self.keys.execute(), &req, self.timeout).await
    }

    pub async fn propose(
        &mut self,
        frame: glint_shared::msg::RgbdFrame,
        method: &str,
        policy: &str,
        seed: u64,
    ) -> Result<glint_shared::msg::Proposal, BusError> {
        let req = glint_shared::msg::ProposeRequest {
            schema: SCHEMA_VERSION,
            header: self.header(),
            frame,
            method: method.into(),
            policy: policy.into(),
            seed,
            crop: self.crop,
        };
        request(&self.session, &self.keys.propose(), &req, self.timeout).await
    }

    pub async fn capture(
        &mut self,
        scenario: &str,
        seed: Option<u64>,
    ) -> Result<glint_shared::msg::RgbdFrame, BusError> {
        let req = glint_shared::msg::CaptureRequest {
            schema: SCHEMA_VERSION,
            header: self.header(),
            scenario: scenario.into(),
            seed,
        };
        request(&self.session, &self.keys.capture(), &req, self.timeout).await
    }

    /// Live nodes of this cell.
    pub async fn live_nodes(&self) -> Result<Vec<String>, BusError> {
        bus::live_nodes(&self.session, &self.keys.alive_all(), Duration::from_secs(2)).await
    }
}
