//! The cell router's access control (Zenoh's own ACL, enforced by the router on every
//! message that crosses a transport; identities come from user/password
//! authentication, see [`crate::config::CellConfig::resolve_access`]). Default: deny.
//!
//! - every identity but the camera may do anything under `glint/**`, except that only the
//!   planner and the runner may query `arm/execute` and `arm/reset` (a deny wins);
//! - the camera may only publish its frames and its log lines, serve `camera/capture`
//!   and its stats, ask the arm for the scene and declare its liveliness token; it
//!   receives anything.

use serde_json::{Value, json};

use crate::keys::NodeName;

/// Every message kind of Zenoh's ACL.
const ALL: [&str; 9] = [
    "put",
    "delete",
    "declare_subscriber",
    "query",
    "reply",
    "declare_queryable",
    "liveliness_token",
    "liveliness_query",
    "declare_liveliness_subscriber",
];

/// The identities that may move the arm.
pub const MAY_MOVE_ARM: [NodeName; 2] = [NodeName::Planner, NodeName::Runner];

fn rule(id: &str, permission: &str, flows: &[&str], messages: &[&str], keys: &[&str]) -> Value {
    json!({ "id": id, "permission": permission, "flows": flows, "messages": messages, "key_exprs": keys })
}

/// The `access_control` section of the router's Zenoh config.
pub fn acl() -> Value {
    let both = ["ingress", "egress"];
    let rules = vec![
        rule("everything", "allow", &both, &ALL, &["glint/**"]),
        rule("arm-motion", "deny", &["ingress"], &["query"], &["glint/*/arm/execute", "glint/*/arm/reset"]),
        rule("camera-publish", "allow", &["ingress"], &["put"], &["glint/*/camera/frames", "glint/*/log/camera"]),
        rule(
            "camera-serve",
            "allow",
            &["ingress"],
            &["declare_queryable", "reply"],
            &["glint/*/camera/capture", "glint/*/stats/camera"],
        ),
        rule("camera-ask", "allow", &["ingress"], &["query"], &["glint/*/arm/scene/get"]),
        rule("camera-alive", "allow", &["ingress"], &["liveliness_token"], &["glint/*/alive/camera"]),
        rule("receive", "allow", &["egress"], &ALL, &["glint/**"]),
    ];
    let subjects: Vec<Value> =
        NodeName::ALL.iter().map(|n| json!({ "id": n.as_str(), "usernames": [n.as_str()] })).collect();
    let others: Vec<&str> = NodeName::ALL.iter().filter(|n| **n != NodeName::Camera).map(|n| n.as_str()).collect();
    let no_motion: Vec<&str> = NodeName::ALL.iter().filter(|n| !MAY_MOVE_ARM.contains(n)).map(|n| n.as_str()).collect();
    json!({
        "enabled": true,
        "default_permission": "deny",
        "rules": rules,
        "subjects": subjects,
        "policies": [
            { "id": "cell", "rules": ["everything"], "subjects": others },
            { "id": "arm-motion", "rules": ["arm-motion"], "subjects": no_motion },
            { "id": "camera", "rules": ["camera-publish", "camera-serve", "camera-ask", "camera-alive", "receive"], "subjects": ["camera"] },
        ],
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_the_planner_and_the_runner_may_move_the_arm() {
        assert_eq!(MAY_MOVE_ARM, [NodeName::Planner, NodeName::Runner]);
        let acl = acl();
        let denied: Vec<&str> =
            acl["policies"][1]["subjects"].as_array().expect("subjects").iter().filter_map(|v| v.as_str()).collect();
        assert_eq!(denied, ["camera", "perception", "arm", "recorder"]);
        assert_eq!(acl["default_permission"], "deny");
        let cam = &acl["policies"][2]["rules"];
        assert!(!cam.as_array().expect("rules").iter().any(|r| r == "everything"), "the camera has no blanket allow");
    }
}
