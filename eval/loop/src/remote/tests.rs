//! Reply parsing, request encoding and the client against a local stand-in of the deploy server.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use super::json_numpy::{decode, encode_f32, encode_f64};
use super::stand_in::read_request;
use super::*;
use probeact_probe::ImageTokens;
use serde_json::json;
use std::io::{BufReader, Write};
use std::net::TcpListener;
use std::sync::mpsc;
use std::time::Duration;

fn client(url: &str) -> RemoteVla {
    RemoteVla::new(RemoteVlaConfig {
        url: url.into(),
        timeout_s: 5.0,
        // Faults and their retries are fault_tests.rs's subject; here every call is one exchange.
        max_retries: 0,
        ..Default::default()
    })
    .unwrap()
}

pub(super) const PROPRIO: [f64; 8] = [0.1, -0.2, 1.0, 3.0, 0.1, 0.0, 0.039, -0.039];

/// The two camera buffers of the test observation (4 × 3 pixels each).
pub(super) struct TestImages {
    pub(super) agentview: Vec<u8>,
    pub(super) eye_in_hand: Vec<u8>,
}

pub(super) fn images() -> TestImages {
    let img = |seed: u8| -> Vec<u8> {
        (0..4 * 3 * 3)
            .map(|i| (i as u8).wrapping_mul(seed))
            .collect()
    };
    TestImages {
        agentview: img(7),
        eye_in_hand: img(11),
    }
}

/// An observation of `imgs` (4 × 3 images) and `proprio`.
pub(super) fn obs<'a>(
    proprio: &'a [f64],
    imgs: &'a TestImages,
    instruction: &'a str,
) -> Observation<'a> {
    let cam = |name: &'a str, rgb: &'a [u8]| CameraImage {
        name,
        width: 4,
        height: 3,
        rgb,
    };
    Observation {
        images: vec![
            cam(crate::cameras::AGENTVIEW, &imgs.agentview),
            cam(crate::cameras::EYE_IN_HAND, &imgs.eye_in_hand),
        ],
        proprio,
        ee: nalgebra::Point3::new(proprio[0], proprio[1], proprio[2]),
        gripper_width: proprio[6] - proprio[7],
        instruction,
        step: 0,
    }
}

/// OpenVLA-OFT's un-normalised actions: gripper in [0, 1] (1 = open in the training data).
fn oft_chunk(n: usize) -> Vec<Vec<f64>> {
    (0..n)
        .map(|i| {
            vec![
                0.01 * i as f64,
                -0.02,
                0.03,
                0.0,
                0.001,
                -0.001,
                if i % 2 == 0 { 0.9 } else { 0.1 },
            ]
        })
        .collect()
}

fn numpy_reply(chunk: &[Vec<f64>]) -> Value {
    Value::Array(chunk.iter().map(|a| encode_f64(a, &[7])).collect())
}

#[test]
fn gripper_binarised_and_inverted() {
    let c = client("http://127.0.0.1:1/act");
    let out = c
        .parse_reply(&numpy_reply(&oft_chunk(8)).to_string())
        .unwrap();
    assert_eq!(out.actions.len(), 8);
    // 0.9 (open in the training data) → LIBERO −1 (open); 0.1 (closed) → +1.
    assert_eq!(out.actions[0][6], -1.0);
    assert_eq!(out.actions[1][6], 1.0);
    assert!((out.actions[3][0] - 0.03).abs() < 1e-12);
    assert!(out.hidden.is_empty());
}

#[test]
fn error_string_plain_and_double_encoded() {
    let c = client("http://127.0.0.1:1/act");
    assert!(matches!(
        c.parse_reply("\"error\""),
        Err(LoopError::ServerError { .. })
    ));
    assert!(matches!(
        c.parse_reply("\"\\\"error\\\"\""),
        Err(LoopError::ServerError { .. })
    ));
    // A double-encoded chunk is accepted.
    let inner = numpy_reply(&oft_chunk(8)).to_string();
    let outer = Value::String(inner).to_string();
    assert_eq!(c.parse_reply(&outer).unwrap().actions.len(), 8);
}

#[test]
fn malformed_replies_name_the_field() {
    let c = client("http://127.0.0.1:1/act");
    let field_of = |r: Result<PolicyOutput, LoopError>| match r {
        Err(LoopError::Protocol { field, .. }) => field,
        other => panic!("expected a protocol error, got {other:?}"),
    };
    assert_eq!(field_of(c.parse_reply("not json")), "$");
    assert_eq!(field_of(c.parse_reply("{\"a\": 1}")), "actions");
    assert_eq!(
        field_of(c.parse_reply(&numpy_reply(&oft_chunk(7)).to_string())),
        "actions"
    );
    let mut short = oft_chunk(8);
    short[2].pop();
    assert_eq!(
        field_of(c.parse_reply(&numpy_reply(&short).to_string())),
        "actions[2]"
    );
    let mut bad = numpy_reply(&oft_chunk(8));
    bad[5]["dtype"] = json!("<i4");
    assert_eq!(field_of(c.parse_reply(&bad.to_string())), "actions[5]");
    assert_eq!(field_of(c.parse_reply("42")), "$");
}

#[test]
fn nan_in_actions_is_an_error() {
    let c = client("http://127.0.0.1:1/act");
    let mut chunk = oft_chunk(8);
    chunk[4][2] = f64::NAN;
    match c.parse_reply(&numpy_reply(&chunk).to_string()) {
        Err(LoopError::NonFinite { what, index }) => {
            assert!(what.contains("actions[4]"), "{what}");
            assert_eq!(index, 2);
        }
        other => panic!("expected NonFinite, got {other:?}"),
    }
}

#[test]
fn plain_lists_and_one_array_are_accepted() {
    let c = client("http://127.0.0.1:1/act");
    let plain = json!(oft_chunk(8));
    assert_eq!(c.parse_reply(&plain.to_string()).unwrap().actions.len(), 8);
    let flat: Vec<f64> = oft_chunk(8).concat();
    let one = encode_f64(&flat, &[8, 7]);
    let out = c.parse_reply(&one.to_string()).unwrap();
    assert_eq!(out.actions[7][6], 1.0);
}

#[test]
fn hidden_states_pooled_and_raw() {
    let c = client("http://127.0.0.1:1/act");
    let pooled: Vec<f32> = (0..4 * 4 * 6).map(|i| i as f32 * 0.5).collect();
    let reply = json!({
        "actions": numpy_reply(&oft_chunk(8)),
        "hidden_states": encode_f32(&pooled, &[4, 4, 6]),
        "hidden_layer": 20,
    });
    let out = c.parse_reply(&reply.to_string()).unwrap();
    assert_eq!(out.hidden.len(), 1);
    let h = &out.hidden[0];
    assert_eq!((h.tokens(), h.dim(), h.layer()), (16, 6, Some(20)));
    assert_eq!(
        h.layout().images[0],
        ImageTokens {
            start: 0,
            rows: 4,
            cols: 4
        }
    );
    assert_eq!(h.data()[7], 3.5);
    // Raw tokens (a square count), two layers.
    let raw: Vec<f32> = vec![0.25; 9 * 2];
    let reply = json!({
        "actions": numpy_reply(&oft_chunk(8)),
        "hidden_states": [encode_f32(&raw, &[9, 2]), encode_f32(&raw, &[9, 2])],
        "hidden_layer": [4, 8],
    });
    let out = c.parse_reply(&reply.to_string()).unwrap();
    assert_eq!(
        out.hidden.iter().map(|h| h.layer()).collect::<Vec<_>>(),
        vec![Some(4), Some(8)]
    );
    assert_eq!(out.hidden[1].layout().images[0].rows, 3);
    // Not a square grid; NaN; wrong number of layers.
    let bad = json!({"actions": numpy_reply(&oft_chunk(8)), "hidden_states": encode_f32(&[0.0; 10], &[5, 2])});
    assert!(matches!(
        c.parse_reply(&bad.to_string()),
        Err(LoopError::Protocol { .. })
    ));
    let nan = json!({"actions": numpy_reply(&oft_chunk(8)), "hidden_states": encode_f32(&[f32::NAN; 4], &[1, 1, 4])});
    assert!(matches!(
        c.parse_reply(&nan.to_string()),
        Err(LoopError::NonFinite { .. })
    ));
    let layers = json!({"actions": numpy_reply(&oft_chunk(8)), "hidden_states": encode_f32(&[0.0; 4], &[1, 1, 4]), "hidden_layer": [1, 2]});
    assert!(matches!(
        c.parse_reply(&layers.to_string()),
        Err(LoopError::Protocol { .. })
    ));
}

#[test]
fn request_matches_the_protocol() {
    let c = client("http://127.0.0.1:1/act");
    let imgs = images();
    let obs = obs(&PROPRIO, &imgs, "pick up the bowl");
    let body = c.request_body(&obs).unwrap();
    let full = decode(&body["full_image"]).unwrap();
    assert_eq!(body["full_image"]["dtype"], "|u1");
    assert_eq!(full.shape, vec![3, 4, 3]);
    assert_eq!(full.data[5], f64::from(imgs.agentview[5]));
    assert_eq!(
        decode(&body["wrist_image"]).unwrap().data[4],
        f64::from(imgs.eye_in_hand[4])
    );
    assert_eq!(body["state"]["dtype"], "<f8");
    assert_eq!(decode(&body["state"]).unwrap().data, PROPRIO.to_vec());
    assert_eq!(body["instruction"], "pick up the bowl");
    // Rotation by 180°: the first pixel becomes the last.
    let rot = RemoteVla::new(RemoteVlaConfig {
        rotate_180: true,
        ..Default::default()
    })
    .unwrap();
    let full = decode(&rot.request_body(&obs).unwrap()["full_image"]).unwrap();
    let n = full.data.len();
    assert_eq!(
        full.data[n - 3..],
        imgs.agentview[..3]
            .iter()
            .map(|b| f64::from(*b))
            .collect::<Vec<_>>()[..]
    );
    // No images, NaN state.
    let no_img = Observation {
        images: Vec::new(),
        ..obs.clone()
    };
    assert!(matches!(
        c.request_body(&no_img),
        Err(LoopError::MissingInput { .. })
    ));
    let mut nan = PROPRIO;
    nan[3] = f64::NAN;
    let obs_nan = Observation {
        proprio: &nan,
        ..obs.clone()
    };
    assert!(matches!(
        c.request_body(&obs_nan),
        Err(LoopError::NonFinite { index: 3, .. })
    ));
}

#[test]
fn config_is_checked() {
    assert!(RemoteVla::new(RemoteVlaConfig {
        url: "127.0.0.1:8777".into(),
        ..Default::default()
    })
    .is_err());
    assert!(RemoteVla::new(RemoteVlaConfig {
        timeout_s: f64::NAN,
        ..Default::default()
    })
    .is_err());
    assert!(RemoteVla::new(RemoteVlaConfig {
        chunk: Some(0),
        ..Default::default()
    })
    .is_err());
}

/// A stand-in for OpenVLA-OFT's deploy server (not the real model): a one-thread HTTP/1.1 server on the
/// loopback that answers `POST /act` like deploy.py — it checks the request's fields and shapes and replies
/// with `reply(request)`, or the string "error" (HTTP 200) when the request is not as deploy.py expects. It
/// serves `n` connections and stops; every request it saw is sent back on the channel.
fn stand_in_server(
    n: usize,
    reply: fn(&Value) -> (u16, String),
) -> (String, mpsc::Receiver<Value>) {
    let listener = TcpListener::bind("127.0.0.1:0").expect("bind the loopback");
    let url = format!(
        "http://{}/act",
        listener.local_addr().expect("local address")
    );
    let (tx, rx) = mpsc::channel();
    std::thread::spawn(move || {
        for stream in listener.incoming().take(n) {
            let Ok(mut stream) = stream else { continue };
            let _ = stream.set_read_timeout(Some(Duration::from_secs(5)));
            let mut reader = BufReader::new(stream.try_clone().expect("clone stream"));
            let (request_line, body) = read_request(&mut reader).unwrap_or_default();
            let (status, text) = if !request_line.starts_with("POST /act ") {
                (404, "{\"detail\":\"Not Found\"}".to_string())
            } else {
                match serde_json::from_slice::<Value>(&body) {
                    Ok(req) if deploy_py_accepts(&req) => {
                        let r = reply(&req);
                        let _ = tx.send(req);
                        r
                    }
                    _ => (200, "\"error\"".to_string()),
                }
            };
            let _ = write!(
                stream,
                "HTTP/1.1 {status} X\r\nContent-Type: application/json\r\nContent-Length: {}\r\nConnection: close\r\n\r\n{text}",
                text.len()
            );
        }
    });
    (url, rx)
}

/// What `get_vla_action` needs: uint8 H×W×3 images under `full_image` and a `wrist` key, an 8-D state, a string.
fn deploy_py_accepts(req: &Value) -> bool {
    let image_ok = |k: &str| {
        req.get(k)
            .and_then(|v| decode(v).ok())
            .is_some_and(|a| a.shape.len() == 3 && a.shape[2] == 3)
            && req[k]["dtype"] == "|u1"
    };
    image_ok("full_image")
        && image_ok("wrist_image")
        && req
            .get("state")
            .and_then(|v| decode(v).ok())
            .is_some_and(|a| a.shape == [8])
        && req.get("instruction").is_some_and(Value::is_string)
}

#[test]
fn talks_to_a_stand_in_deploy_server() {
    let (url, seen) = stand_in_server(2, |req| {
        if req["instruction"] == "" {
            return (200, "\"error\"".into());
        }
        // Echo the instruction length into dx so the test sees the request arrived intact.
        let n = req["instruction"].as_str().map_or(0, str::len) as f64;
        let mut chunk = oft_chunk(8);
        chunk[0][0] = n;
        let pooled = vec![1.5f32; 16 * 4];
        let reply = json!({"actions": numpy_reply(&chunk), "hidden_states": encode_f32(&pooled, &[4, 4, 4]), "hidden_layer": 12});
        (200, reply.to_string())
    });
    let mut vla = client(&url);
    let imgs = images();
    let o = obs(&PROPRIO, &imgs, "put the bowl on the plate");
    let out = vla.act(&o).unwrap();
    assert_eq!(out.actions.len(), 8);
    assert_eq!(out.actions[0][0], 25.0);
    assert_eq!(out.actions[0][6], -1.0);
    assert_eq!(out.hidden[0].layer(), Some(12));
    let req = seen.recv_timeout(Duration::from_secs(5)).unwrap();
    assert_eq!(decode(&req["state"]).unwrap().data, PROPRIO.to_vec());
    // The stand-in fails (as a server exception would) on an empty instruction: "error" with HTTP 200.
    assert!(matches!(
        vla.act(&obs(&PROPRIO, &imgs, "")),
        Err(LoopError::ServerError { .. })
    ));
    assert_eq!(
        seen.recv_timeout(Duration::from_secs(5)).unwrap()["instruction"],
        ""
    );
    // The client's own shape check stops an inconsistent image before anything is sent.
    let mut bad_imgs = images();
    bad_imgs.eye_in_hand.pop();
    let bad = obs(&PROPRIO, &bad_imgs, "x");
    assert!(matches!(vla.act(&bad), Err(LoopError::Shape { .. })));
    assert!(seen.try_recv().is_err());
}
